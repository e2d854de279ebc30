"""Scenario parameter files (docs/design.md §6): every shipped file loads; bad files fail clearly.

Bad files are copies of a real scenario with one thing broken, written to tmp_path;
each error must be a ConfigError whose message names the file and the offending key.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from pathlib import Path

import pytest
import yaml
from _repo import REPO

from ums_control.config import (
    SPR_POINTER,
    ConfigError,
    available_scenarios,
    load_scenario,
    resolve_scenario,
)
from ums_control.core.class1_sim import Class1Scenario
from ums_control.core.scenario import FJMScenario, USVScenario
from ums_control.params import required_names, specs_for

CONFIG = REPO / "config"
FILES = sorted(CONFIG.glob("*.yaml"))
REQUIRED = (  # docs/design.md §6
    "fjm_smo_hsmc",
    "fjm_pbsmo_pbhsmc",
    "fjm_pbsmo_pbhsmc_sat",
    "fjm_tuned",
    "usv_pbhsmc",
    "usv_pbhsmc_sat",
)
PAPER_OBSERVER_FILES = ("fjm_smo_hsmc", "fjm_pbsmo_pbhsmc", "fjm_pbsmo_pbhsmc_sat")


def raw_of(path: Path) -> dict:
    with path.open(encoding="utf-8") as fh:
        return yaml.safe_load(fh)


def params(raw: dict, section: str) -> dict:
    for key in (section, f"/**/{section}"):
        if key in raw:
            return raw[key]["ros__parameters"]
    return {}


def test_config_dir_has_files() -> None:
    assert len(FILES) >= 5


@pytest.mark.parametrize("name", REQUIRED)
def test_required_scenarios_exist(name: str) -> None:
    assert (CONFIG / f"{name}.yaml").is_file(), f"docs/design.md §6 requires config/{name}.yaml"


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_every_file_loads_and_matches_yaml(path: Path) -> None:
    sf = load_scenario(path)
    raw = raw_of(path)
    common = raw["/**"]["ros__parameters"]
    plant, ctl = params(raw, "plant"), params(raw, "controller")
    assert sf.name == path.stem and sf.scenario.name == path.stem
    assert sf.model == common["model"]
    scn = sf.scenario
    assert math.isclose(scn.run.dt, 1.0 / common.get("rate", 1000.0), rel_tol=1e-15)
    if "duration" in plant:
        assert scn.run.duration == plant["duration"]
    if "disturbance" in plant:
        assert scn.run.disturbance == plant["disturbance"]
    if "initial_state" in plant:
        assert list(scn.initial_state) == [float(v) for v in plant["initial_state"]]
    g = scn.controller
    for key in ("alpha", "beta", "k1", "k2", "phi"):
        if key in ctl:
            assert getattr(g, key) == ctl[key], key
    if "c" in ctl:
        assert list(g.c) == ctl["c"]
    if "lambda" in ctl:
        assert list(g.lam) == ctl["lambda"]
    if sf.model == "fjm":
        assert isinstance(scn, FJMScenario)
        obs = params(raw, "observer")
        assert scn.observer.kind == obs.get("type", "pbsmo")
        if "eta" in obs:
            assert list(scn.observer.eta) == obs["eta"]
        if "mu" in obs:
            assert list(scn.observer.mu) == obs["mu"]
        if "type" in ctl:
            assert g.kind == ctl["type"]
        for f in ("J", "I", "m", "L", "K", "B_m", "g"):
            if f in common:
                assert getattr(scn.params, f) == common[f]
    elif sf.model == "class1":
        assert isinstance(scn, Class1Scenario)
        assert list(scn.model.values) == common["system"]["values"]
        assert list(scn.observer.eta) == params(raw, "observer")["eta"]
    else:
        assert isinstance(scn, USVScenario)
        for key in ("k3", "k4"):
            if key in ctl:
                assert getattr(g, key) == ctl[key]
        for f in ("m11", "m22", "m33", "d11", "d22", "d33"):
            if f in common:
                assert getattr(scn.params, f) == common[f]


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_warnings_only_for_spr_violations(path: Path) -> None:
    """Lemma 3: one warning naming each violated 0 < μ2 < μ1η1, 0 < μ4 < μ3η3; nothing else."""
    sf = load_scenario(path)
    if sf.model != "fjm":
        assert sf.warnings == []
        return
    obs = sf.scenario.observer  # type: ignore[union-attr]
    (m1, m2, m3, m4), (e1, _, e3, _) = obs.mu, obs.eta
    violated = [
        name for name, bad in (("mu2", not m2 < m1 * e1), ("mu4", not m4 < m3 * e3)) if bad
    ]
    assert len(sf.warnings) == (1 if violated else 0), sf.warnings
    for w in sf.warnings:
        assert "Lemma 3" in w and SPR_POINTER in w
        assert [n for n in ("mu2", "mu4") if f"{n} = " in w] == violated


@pytest.mark.parametrize("name", PAPER_OBSERVER_FILES)
def test_paper_gains_warn(name: str) -> None:
    sf = load_scenario(CONFIG / f"{name}.yaml")
    assert len(sf.warnings) == 1  # one line: both inequalities fail with the paper's gains
    assert "mu2 = 0.88 >= mu1*eta1" in sf.warnings[0] and "mu4 = 0.28" in sf.warnings[0]


def test_spr_file_has_no_warning() -> None:
    sf = load_scenario(CONFIG / "fjm_pbsmo_pbhsmc_spr.yaml")
    assert sf.warnings == []
    (m1, m2, m3, m4), (e1, _, e3, _) = sf.scenario.observer.mu, sf.scenario.observer.eta
    assert 0 < m2 < m1 * e1 and 0 < m4 < m3 * e3


# --------------------------------------------------------------------- bad files

BASE = CONFIG / "fjm_pbsmo_pbhsmc.yaml"
USV_BASE = CONFIG / "usv_pbhsmc.yaml"


def write(tmp_path: Path, raw: dict | None = None, text: str | None = None, name="bad") -> Path:
    p = tmp_path / f"{name}.yaml"
    p.write_text(text if text is not None else yaml.safe_dump(raw), encoding="utf-8")
    return p


def broken(section: str, key: str, value, base: Path = BASE) -> dict:
    raw = copy.deepcopy(raw_of(base))
    raw[section if section == "/**" else f"/**/{section}"]["ros__parameters"][key] = value
    return raw


def expect_error(path: Path, *needles: str) -> str:
    with pytest.raises(ConfigError) as exc:
        load_scenario(path)
    msg = str(exc.value)
    assert str(path) in msg, msg
    for n in needles:
        assert n in msg, (n, msg)
    assert "\n" not in msg
    return msg


def test_copy_of_real_file_loads(tmp_path: Path) -> None:
    p = write(tmp_path, copy.deepcopy(raw_of(BASE)), name="copy")
    sf = load_scenario(p)
    assert sf.name == "copy"
    assert sf.scenario == dataclasses.replace(load_scenario(BASE).scenario, name="copy")


@pytest.mark.parametrize(
    ("section", "key", "value", "needle"),
    [
        ("controller", "k_one", 1.0, "controller.k_one"),  # unknown key
        ("observer", "etaa", [0.1, 0.1, 0.1, 0.1], "observer.etaa"),
        ("/**", "stiffness", 10.0, "stiffness"),  # unknown common key
        ("controller", "k1", "fast", "controller.k1"),  # wrong type
        ("controller", "alpha", [7.2], "controller.alpha"),
        ("observer", "eta", "0.5", "observer.eta"),
        ("controller", "k1", -1, "controller.k1"),  # non-positive gain
        ("controller", "phi", 0.0, "controller.phi"),
        ("/**", "K", -10.0, "K"),
        ("observer", "mu", [0.2, -0.88, 0.12, 0.28], "observer.mu"),
        ("observer", "eta", [0.55, 0.21, 0.44], "observer.eta"),  # wrong length
        ("controller", "c", [4.5, 5.0, 1.0], "controller.c"),
        ("controller", "sigma", "cubic", "controller.sigma"),  # not a choice
        ("observer", "type", "ekf", "observer.type"),
        ("plant", "disturbance", "gale", "plant.disturbance"),
        ("plant", "seed", 1.5, "plant.seed"),
        ("controller", "k2", float("nan"), "controller.k2"),
    ],
)
def test_bad_value_names_file_and_key(tmp_path, section, key, value, needle) -> None:
    expect_error(write(tmp_path, broken(section, key, value)), needle)


def test_bad_common_value_names_its_section(tmp_path: Path) -> None:
    """A bad value written under /** is reported under /** (where the user wrote it)."""
    msg = expect_error(write(tmp_path, broken("/**", "K", -10.0)), "K")
    assert "/**.K" in msg, msg


def test_usv_wrong_length_and_unknown_key(tmp_path: Path) -> None:
    expect_error(
        write(tmp_path, broken("controller", "c", [1.0, 1.25], USV_BASE), name="u1"),
        "controller.c",
    )
    expect_error(
        write(tmp_path, broken("controller", "eta", [1.0] * 4, USV_BASE), name="u2"),
        "controller.eta",
    )


def test_usv_has_no_observer_section(tmp_path: Path) -> None:
    raw = copy.deepcopy(raw_of(USV_BASE))
    raw["/**/observer"] = copy.deepcopy(raw_of(BASE)["/**/observer"])
    expect_error(write(tmp_path, raw), "observer")


def test_missing_model(tmp_path: Path) -> None:
    raw = copy.deepcopy(raw_of(BASE))
    del raw["/**"]["ros__parameters"]["model"]
    expect_error(write(tmp_path, raw), "model")


def test_unknown_model(tmp_path: Path) -> None:
    expect_error(write(tmp_path, broken("/**", "model", "crane")), "model", "crane")


def test_empty_file(tmp_path: Path) -> None:
    msg = expect_error(write(tmp_path, text=""))
    assert "empty" in msg
    expect_error(write(tmp_path, text="# only a comment\n", name="comment"))


def test_not_yaml(tmp_path: Path) -> None:
    text = BASE.read_text(encoding="utf-8").replace("k1: 1.15", "k1: [1.15\n  k2: {")
    msg = expect_error(write(tmp_path, text=text))
    assert "YAML" in msg


def test_not_a_mapping(tmp_path: Path) -> None:
    expect_error(write(tmp_path, text="- just\n- a list\n"))


def test_unknown_section(tmp_path: Path) -> None:
    raw = copy.deepcopy(raw_of(BASE))
    raw["/**/estimator"] = raw.pop("/**/observer")
    expect_error(write(tmp_path, raw), "estimator")


def test_section_without_ros_parameters(tmp_path: Path) -> None:
    raw = copy.deepcopy(raw_of(BASE))
    raw["/**/controller"] = {"params": raw["/**/controller"]["ros__parameters"]}
    expect_error(write(tmp_path, raw), "controller")


def test_replay_needs_a_sequence_and_nominal_is_fjm_only(tmp_path: Path) -> None:
    expect_error(write(tmp_path, broken("plant", "disturbance", "replay"), name="r"), "replay")
    expect_error(
        write(tmp_path, broken("plant", "disturbance", "nominal", USV_BASE), name="n"),
        "plant.disturbance",
    )


def _required_keys() -> list[tuple[str, str, str]]:
    """(file, section key, parameter) for every required parameter of the shipped files."""
    out = []
    for path in (BASE, USV_BASE):
        for section, body in raw_of(path).items():
            params = body["ros__parameters"]
            name = "common" if section == "/**" else section.removeprefix("/**/")
            model = raw_of(path)["/**"]["ros__parameters"]["model"]
            for key in params:
                if specs_for(model, name)[key].required:
                    out.append((path.name, section, key))
    return out


REQUIRED_KEYS = _required_keys()


def test_every_gain_is_required() -> None:
    """The required set is the model, the rate, the physical parameters and every gain."""
    keys = {key for _, _, key in REQUIRED_KEYS}
    for gain in ("eta", "mu", "w_bar", "gamma", "k1", "k2", "k3", "k4", "phi", "alpha", "K"):
        assert gain in keys
    assert "duration" not in keys and "effort_limit" not in keys


@pytest.mark.parametrize(
    "file,section,key", REQUIRED_KEYS, ids=[f"{f}-{k}" for f, _, k in REQUIRED_KEYS]
)
def test_a_file_that_omits_a_required_key_is_refused(
    tmp_path: Path, file: str, section: str, key: str
) -> None:
    """Fail closed: a missing gain is one line naming the file, the section and the key."""
    raw = copy.deepcopy(raw_of(CONFIG / file))
    del raw[section]["ros__parameters"][key]
    path = write(tmp_path, raw)
    with pytest.raises(ConfigError) as exc:
        load_scenario(path)
    msg = str(exc.value)
    expected = (
        "missing (expected one of fjm, usv, class1)"
        if key == "model"
        else "missing required parameter"
    )
    assert str(path) in msg and expected in msg and key in msg
    assert "\n" not in msg


def test_an_optional_key_may_be_omitted(tmp_path: Path) -> None:
    """Run settings and safety limits keep their defaults when a file leaves them out."""
    raw = copy.deepcopy(raw_of(BASE))
    del raw["/**/controller"]["ros__parameters"]["effort_limit"]
    del raw["/**/plant"]["ros__parameters"]["duration"]
    sf = load_scenario(write(tmp_path, raw))
    assert sf.scenario.controller.effort_limit == 0.0 and sf.scenario.run.duration == 30.0


def test_a_misspelt_key_names_the_closest(tmp_path: Path) -> None:
    raw = copy.deepcopy(raw_of(BASE))
    params = raw["/**/controller"]["ros__parameters"]
    params["k_1"] = params.pop("k1")
    with pytest.raises(
        ConfigError, match=r"controller\.k_1: unknown parameter .*did you mean k1\?"
    ):
        load_scenario(write(tmp_path, raw))


# --------------------------------------------------------------------- resolution


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_resolve_by_name_and_path(path: Path) -> None:
    by_name = resolve_scenario(path.stem)
    assert by_name.name == path.name and by_name.is_file()
    assert resolve_scenario(path) == path
    assert resolve_scenario(str(path)) == path
    assert path.stem in available_scenarios()
    assert load_scenario(path.stem).scenario == load_scenario(path).scenario


def test_resolve_unknown_name() -> None:
    with pytest.raises(ConfigError) as exc:
        resolve_scenario("no_such_scenario_xyz")
    assert "no_such_scenario_xyz" in str(exc.value)


def test_resolve_from_env_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    write(tmp_path, copy.deepcopy(raw_of(BASE)), name="my_custom_scenario")
    monkeypatch.setenv("UMS_CONTROL_CONFIG_DIR", str(tmp_path))
    p = resolve_scenario("my_custom_scenario")
    assert p == tmp_path / "my_custom_scenario.yaml"
    assert load_scenario("my_custom_scenario").name == "my_custom_scenario"


def test_parameters_page_lists_exactly_the_required_keys() -> None:
    """docs/parameters.md's table of required keys is the schema's, row by row."""
    page = (CONFIG.parent / "docs" / "parameters.md").read_text(encoding="utf-8")
    listed: dict[tuple[str, str], set[str]] = {}
    for line in page.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) != 3 or "`" not in cells[2] or cells[0] == "model":
            continue
        section = cells[1].split("`")[1].removeprefix("/**/").replace("/**", "common")
        for model in cells[0].split(", "):
            keys = {k for k in cells[2].split("`")[1::2]}
            listed.setdefault((model, section), set()).update(keys)
    expected: dict[tuple[str, str], set[str]] = {}
    for model in ("fjm", "usv"):
        common = set(required_names(model, "common"))
        expected[(model, "common")] = common
        for section in ("plant", "observer", "controller"):
            own = set(required_names(model, section)) - common
            if own:
                expected[(model, section)] = own
    assert listed == expected
