"""Bad scenario / parameter files and bad ``param set`` values (docs/design.md §6, §7).

* :func:`ums_control.config.load_scenario` refuses every bad file with a
  :class:`ConfigError` whose message is one line naming the file and the key.
* ``python -m ums_control.cli simulate BAD.yaml`` exits 2 with one ``error: ...``
  line on stderr naming the file and the key, and no traceback.
* A node started with a bad ``--params-file`` exits 2 with a one-line error and no
  traceback (when rcl itself refuses the file before our code runs: non-zero
  exit, no traceback).
* Hypothesis mutates the shipped scenarios (a random key of a random section gets a
  random bad value): the file either still validates — and then the value kept is
  the one written, every value satisfies the schema's bounds (type, finiteness,
  minimum, maximum, positivity, length, choices; :func:`schema_violation`, written
  from :class:`~ums_control.params.ParamSpec`'s fields, not from the loader) and the
  run length and sample period the nodes derive exist — or ConfigError names that
  key; never another exception.
* ``ros2 param set`` equivalents (``Node.set_parameters`` and the
  ``set_parameters`` service) with bad values are refused with a reason and leave
  the gains unchanged; a fuzzed value that is accepted satisfies the schema's (or
  the ROS-only parameter's) bounds and is the value the controller then uses.
"""

from __future__ import annotations

import copy
import itertools
import math
import os
import re
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml
from _inprocess import node_in_process, ros_context
from _procs import REPO, domain_id, message_lines, run_many
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from ums_control import interface as itf
from ums_control.config import ConfigError, load_scenario
from ums_control.params import ParamSpec, node_specs, specs_for

CONFIG = REPO / "config"
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["ROS_LOG_DIR"] = tempfile.mkdtemp(prefix="ums_fuzz_config_roslog_")

BASE = {
    "fjm": yaml.safe_load((CONFIG / "fjm_pbsmo_pbhsmc.yaml").read_text(encoding="utf-8")),
    "usv": yaml.safe_load((CONFIG / "usv_pbhsmc.yaml").read_text(encoding="utf-8")),
}


def _sec(doc: dict[str, Any], name: str) -> dict[str, Any]:
    """Section ``name`` (``/**``, ``plant``, ...) of a shipped file (keyed ``/**/plant``)."""
    return doc[name if name.startswith("/**") else f"/**/{name}"]["ros__parameters"]


def edit(model: str, fn: Callable[[dict[str, Any]], None]) -> dict[str, Any]:
    doc = copy.deepcopy(BASE[model])
    fn(doc)
    return doc


def _set(section: str, key: str, value: Any) -> Callable[[dict[str, Any]], None]:
    def fn(doc: dict[str, Any]) -> None:
        _sec(doc, section)[key] = value

    return fn


def _del(section: str, key: str) -> Callable[[dict[str, Any]], None]:
    def fn(doc: dict[str, Any]) -> None:
        del _sec(doc, section)[key]

    return fn


def _put(name: str, body: Any) -> Callable[[dict[str, Any]], None]:
    def fn(doc: dict[str, Any]) -> None:
        doc[name] = body

    return fn


def key_named(message: str, key: str) -> bool:
    """The message names ``key``: ``<section>.<key>:``, ``<section>.<key>[i]:``, ``<key>:``.

    A section is named as ``<section>:`` or ``<section>.ros__parameters:``.
    """
    pattern = rf"(^|[./\s]){re.escape(key)}(\[\d+\]|\.ros__parameters)?:"
    return re.search(pattern, message) is not None


# (id, content, key the message must name or None, another substring or None)
# content: a dict (dumped with yaml.safe_dump), str (written as is) or bytes.
HUGE_INT = 10**400
BAD_FILES: list[tuple[str, Any, str | None, str | None]] = [
    ("missing-model", edit("fjm", _del("/**", "model")), "model", None),
    ("bad-model", edit("fjm", _set("/**", "model", "boat")), "model", None),
    ("model-mismatch", edit("fjm", _set("controller", "model", "usv")), "model", None),
    ("unknown-key", edit("fjm", _set("controller", "foo", 1.0)), "foo", None),
    ("unknown-common-key", edit("fjm", _set("/**", "bogus", 1.0)), "bogus", None),
    ("usv-key-in-fjm", edit("fjm", _set("/**", "m11", 200.0)), "m11", None),
    ("string-gain", edit("fjm", _set("controller", "k1", "fast")), "k1", None),
    ("numeric-string-gain", edit("fjm", _set("controller", "k1", "1.15")), "k1", None),
    ("list-for-number", edit("fjm", _set("controller", "alpha", [1.0, 2.0])), "alpha", None),
    ("dict-for-number", edit("fjm", _set("controller", "beta", {"a": 1})), "beta", None),
    ("null-gain", edit("fjm", _set("controller", "k2", None)), "k2", None),
    ("bool-for-number", edit("fjm", _set("controller", "beta", True)), "beta", None),
    ("number-for-list", edit("fjm", _set("controller", "c", 4.5)), "c", None),
    ("string-for-list", edit("fjm", _set("controller", "c", "4.5, 5.0")), "c", None),
    ("negative-gain", edit("fjm", _set("controller", "k2", -1.0)), "k2", None),
    ("zero-gain", edit("fjm", _set("controller", "phi", 0.0)), "phi", None),
    (
        "negative-array-gain",
        edit("fjm", _set("observer", "mu", [0.2, -0.9, 0.1, 0.3])),
        "mu",
        None,
    ),
    ("zero-model-param", edit("fjm", _set("/**", "J", 0.0)), "J", None),
    ("negative-usv-param", edit("usv", _set("/**", "m11", -200.0)), "m11", None),
    ("nan-gain", edit("fjm", _set("controller", "k1", math.nan)), "k1", None),
    ("inf-rate", edit("fjm", _set("/**", "rate", math.inf)), "rate", None),
    (
        "nan-in-array",
        edit("fjm", _set("observer", "eta", [0.55, math.nan, 0.44, 0.65])),
        "eta",
        None,
    ),
    ("short-array", edit("fjm", _set("observer", "eta", [0.55, 0.21])), "eta", None),
    ("long-array", edit("fjm", _set("plant", "initial_state", [0.0] * 5)), "initial_state", None),
    ("empty-array", edit("fjm", _set("controller", "lambda", [])), "lambda", None),
    ("string-in-array", edit("fjm", _set("observer", "mu", [0.2, "x", 0.1, 0.3])), "mu", None),
    (
        "usv-short-array",
        edit("usv", _set("controller", "effort_limit", [1.0])),
        "effort_limit",
        None,
    ),
    ("bad-choice", edit("fjm", _set("controller", "sigma", "cubic")), "sigma", None),
    ("bad-mode", edit("fjm", _set("plant", "mode", "fast")), "mode", None),
    ("float-seed", edit("fjm", _set("plant", "seed", 1.5)), "seed", None),
    ("negative-seed", edit("fjm", _set("plant", "seed", -1)), "seed", None),
    ("usv-hsmc", edit("usv", _set("controller", "type", "hsmc")), "type", None),
    ("fjm-replay", edit("fjm", _set("plant", "disturbance", "replay")), "disturbance", None),
    ("usv-nominal", edit("usv", _set("plant", "disturbance", "nominal")), "disturbance", None),
    ("huge-int-gain", edit("fjm", _set("controller", "k1", HUGE_INT)), "k1", None),
    ("huge-int-in-array", edit("fjm", _set("controller", "c", [HUGE_INT, 5.0])), "c", None),
    (
        "unknown-section",
        edit("fjm", _put("planner", {"ros__parameters": {"x": 1}})),
        "planner",
        None,
    ),
    (
        "section-without-ros-parameters",
        edit("fjm", _put("plant", {"mode": "lockstep"})),
        "plant",
        None,
    ),
    (
        "section-extra-key",
        edit("fjm", _put("plant", {"ros__parameters": {}, "x": 1})),
        "plant",
        None,
    ),
    (
        "ros-parameters-list",
        edit("fjm", _put("controller", {"ros__parameters": [1, 2]})),
        "controller",
        None,
    ),
    ("section-is-scalar", edit("fjm", _put("observer", 5)), "observer", None),
    (
        "observer-in-usv",
        edit("usv", _put("observer", {"ros__parameters": {"type": "smo"}})),
        "observer",
        None,
    ),
    ("empty-file", "", None, "empty"),
    ("comments-only", "# nothing here\n", None, "empty"),
    ("not-yaml", "{[", None, "YAML"),
    ("not-yaml-indent", "/**:\n  ros__parameters:\n model: fjm\n   rate: 1\n", None, "YAML"),
    ("binary", bytes(range(256)) * 4, None, None),
    ("control-chars", b"\x00\x01\x02\x03 model: fjm\n", None, None),
    ("yaml-list", "- 1\n- 2\n", None, "mapping"),
    ("yaml-scalar", "42\n", None, "mapping"),
]
# A !!python/object tag must be refused (yaml.safe_load): it would run a command.
PYTHON_TAGS = [
    ("python-apply", '!!python/object/apply:os.system ["touch {marker}"]\n'),
    (
        "python-apply-in-value",
        "/**:\n  ros__parameters:\n"
        '    model: !!python/object/apply:os.system ["touch {marker}"]\n',
    ),
    ("python-name", "/**:\n  ros__parameters:\n    model: !!python/name:os.system\n"),
    ("python-new", '!!python/object/new:subprocess.Popen [["touch", "{marker}"]]\n'),
]


def write(path: Path, content: Any) -> Path:
    if isinstance(content, bytes):
        path.write_bytes(content)
    elif isinstance(content, str):
        path.write_text(content, encoding="utf-8")
    else:
        path.write_text(yaml.safe_dump(content, sort_keys=False), encoding="utf-8")
    return path


def check_config_error(message: str, path: Path, key: str | None, extra: str | None) -> None:
    assert message.strip(), "empty error message"
    assert "\n" not in message.strip(), f"multi-line error: {message!r}"
    assert str(path) in message, f"error does not name the file {path}: {message!r}"
    if key is not None:
        assert key_named(message, key), f"error does not name the key {key!r}: {message!r}"
    if extra is not None:
        assert extra.lower() in message.lower(), f"{extra!r} not in {message!r}"


def test_shipped_scenarios_load() -> None:
    """The bases of the mutations are valid."""
    for name in ("fjm_pbsmo_pbhsmc", "usv_pbhsmc"):
        sf = load_scenario(CONFIG / f"{name}.yaml")
        assert sf.scenario.run.steps > 0


@pytest.mark.parametrize(
    ("case", "content", "key", "extra"), BAD_FILES, ids=[c[0] for c in BAD_FILES]
)
def test_load_scenario_rejects_bad_file(
    tmp_path: Path, case: str, content: Any, key: str | None, extra: str | None
) -> None:
    """ConfigError, one line, naming the file and the key (never another exception)."""
    path = write(tmp_path / f"{case}.yaml", content)
    try:
        load_scenario(path)
    except ConfigError as exc:
        check_config_error(str(exc), path, key, extra)
    except Exception as exc:  # noqa: BLE001
        pytest.fail(f"load_scenario({case}) raised {type(exc).__name__}, not ConfigError: {exc}")
    else:
        pytest.fail(f"load_scenario accepted the bad file {case}")


@pytest.mark.parametrize(("case", "text"), PYTHON_TAGS, ids=[c[0] for c in PYTHON_TAGS])
def test_python_tags_are_refused(tmp_path: Path, case: str, text: str) -> None:
    """``!!python/...`` tags: ConfigError, and nothing is executed (safe_load only)."""
    marker = tmp_path / "pwned"
    path = write(tmp_path / f"{case}.yaml", text.format(marker=marker))
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    check_config_error(str(info.value), path, None, None)
    assert not marker.exists(), "a YAML tag executed code"


def test_missing_file_is_a_config_error(tmp_path: Path) -> None:
    path = tmp_path / "nope.yaml"
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    check_config_error(str(info.value), path, None, None)


@pytest.mark.parametrize(
    ("case", "fn", "key"),
    [
        ("rate-period-below-1ns", _set("/**", "rate", 1.0e12), "rate"),
        ("rate-period-overflows", _set("/**", "rate", 1.0e-300), "rate"),
        ("duration-steps-overflow", _set("plant", "duration", 1.0e308), "duration"),
    ],
)
def test_accepted_scenarios_are_runnable(tmp_path: Path, case: str, fn: Any, key: str) -> None:
    """A scenario that validates must give a run length and a sample period.

    The nodes compute ``period_ns(rate)`` and ``run.steps`` at start-up and the
    offline simulator ``run.steps``; a value that makes them raise must be refused
    by the loader (ConfigError naming the key), not crash the run later.
    """
    path = write(tmp_path / f"{case}.yaml", edit("fjm", fn))
    try:
        sf = load_scenario(path)
    except ConfigError as exc:
        check_config_error(str(exc), path, key, None)
        return
    try:
        steps = sf.scenario.run.steps
        itf.period_ns(float(sf.sections["plant"]["rate"]))
    except Exception as exc:  # noqa: BLE001
        pytest.fail(
            f"load_scenario accepted {key} = {sf.sections['plant'][key]!r} but the run "
            f"cannot be built from it: {type(exc).__name__}: {exc}"
        )
    assert isinstance(steps, int)


# --------------------------------------------------------------------------- processes


CLI_CASES = [
    "missing-model",
    "string-gain",
    "short-array",
    "unknown-section",
    "empty-file",
    "not-yaml",
    "binary",
    "huge-int-gain",
]


def test_cli_simulate_bad_files_exit_2_with_one_line(tmp_path: Path) -> None:
    """``ums-control simulate BAD`` → exit 2, one ``error: ...`` line (file, key), no traceback."""
    cases = {c[0]: c for c in BAD_FILES if c[0] in CLI_CASES}
    files = {name: write(tmp_path / f"{name}.yaml", c[1]) for name, c in cases.items()}
    dur = write(tmp_path / "huge-duration.yaml", edit("fjm", _set("plant", "duration", 1e308)))
    cmds = {
        name: [sys.executable, "-m", "ums_control.cli", "simulate", str(f), "-q"]
        for name, f in files.items()
    }
    cmds["huge-duration"] = [sys.executable, "-m", "ums_control.cli", "simulate", str(dur), "-q"]
    results = run_many(cmds, tmp_path / "procs")
    failures = []
    for name, res in results.items():
        key = cases[name][2] if name in cases else "duration"
        path = files.get(name, dur)
        lines = message_lines(res.stderr)
        problems = []
        if res.returncode != 2:
            problems.append(f"exit {res.returncode}")
        if "Traceback" in res.stderr:
            problems.append("traceback")
        if len(lines) != 1 or not lines[0].startswith("error: "):
            problems.append(f"not one 'error:' line: {lines[-3:]!r}")
        elif str(path) not in lines[0]:
            problems.append(f"file not named: {lines[0]!r}")
        elif key is not None and not key_named(lines[0], key):
            problems.append(f"key {key!r} not named: {lines[0]!r}")
        if problems:
            failures.append(f"{name}: {'; '.join(problems)}")
    assert not failures, "\n".join(failures)


# (name, node module, file content, key our error must name, rcl refuses the file itself)
NODE_CASES: list[tuple[str, str, Any, str | None, bool]] = [
    ("string-gain", "controller_node", edit("fjm", _set("controller", "k1", "fast")), "k1", False),
    ("negative-gain", "controller_node", edit("fjm", _set("controller", "k1", -1.0)), "k1", False),
    (
        "wrong-length",
        "controller_node",
        edit("fjm", _set("controller", "c", [1.0, 2.0, 3.0])),
        "c",
        False,
    ),
    ("bad-model", "controller_node", edit("fjm", _set("/**", "model", "boat")), "model", False),
    (
        "observer-nan",
        "observer_node",
        edit("fjm", _set("observer", "eta", [0.55, math.nan, 0.44, 0.65])),
        "eta",
        False,
    ),
    ("plant-bad-mode", "plant_node", edit("usv", _set("plant", "mode", "fast")), "mode", False),
    (
        "rate-period-below-1ns",
        "controller_node",
        edit("fjm", _set("/**", "rate", 1.0e12)),
        "rate",
        False,
    ),
    (
        "duration-overflow",
        "plant_node",
        edit("fjm", _set("plant", "duration", 1.0e308)),
        "duration",
        False,
    ),
    ("not-yaml", "controller_node", "{[", None, True),
    ("binary", "controller_node", bytes(range(256)) * 4, None, True),
]


def test_nodes_refuse_bad_params_files(tmp_path: Path) -> None:
    """``python -m ums_control.ros.<node> --ros-args --params-file BAD`` → exit 2, one line."""
    pytest.importorskip("rclpy")
    cmds = {}
    for name, module, content, _, _ in NODE_CASES:
        f = write(tmp_path / f"{name}.yaml", content)
        cmds[name] = [
            sys.executable,
            "-m",
            f"ums_control.ros.{module}",
            "--ros-args",
            "--params-file",
            str(f),
        ]
    results = run_many(cmds, tmp_path / "procs", timeout=45.0)
    failures = []
    for name, _, _, key, rcl_refuses in NODE_CASES:
        res = results[name]
        problems = []
        if "Traceback" in res.stderr:
            problems.append("traceback: " + res.stderr.strip().splitlines()[-1])
        if rcl_refuses:
            if res.returncode in (0, None) or res.returncode < 0:
                problems.append(f"exit {res.returncode}")
        else:
            lines = message_lines(res.stderr)
            errors = [ln for ln in lines if "error:" in ln]
            if res.returncode != 2:
                problems.append(f"exit {res.returncode}")
            if len(errors) != 1 or len(lines) != 1:
                problems.append(f"not one error line: {lines[-3:]!r}")
            elif key is not None and not key_named(errors[0], key):
                problems.append(f"key {key!r} not named: {errors[0]!r}")
        if problems:
            failures.append(f"{name}: {'; '.join(problems)}")
    assert not failures, "\n".join(failures)


# --------------------------------------------------------------------------- hypothesis

HYP = settings(
    max_examples=150,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
    # no shrinking: a failing draw is printed as found (labelled section, key, value),
    # which keeps a failing run as fast as a passing one
    phases=[Phase.explicit, Phase.reuse, Phase.generate],
)
bad_value = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**6), 10**6),
    st.sampled_from([HUGE_INT, -HUGE_INT, 2**63, 2**64]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, -1.0, 1e308, 1e-308, 1e12, 1e-12, math.nan, -math.inf]),
    st.text(max_size=8),
    st.sampled_from(["", "fast", "1.0", "tanh", "linear", "pbhsmc", "smo", "uniform", "none"]),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=7),
    st.lists(st.floats(0.01, 10.0), min_size=1, max_size=7),
    st.lists(st.one_of(st.integers(-5, 5), st.text(max_size=3), st.none()), max_size=5),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
)
bad_section = st.sampled_from(
    [
        None,
        5,
        "text",
        [1, 2],
        {"ros__parameters": [1]},
        {"ros__parameters": 5},
        {"params": {}},
        {"ros__parameters": {}, "extra": 1},
    ]
)


@pytest.fixture(scope="module")
def mutation_dir() -> Iterator[Path]:
    with tempfile.TemporaryDirectory(prefix="ums_fuzz_config_") as d:
        yield Path(d)


def _bounds_violation(spec: Any, x: float) -> str | None:
    if not math.isfinite(x):
        return f"{x!r} is not finite"
    if getattr(spec, "positive", False) and x <= 0.0:
        return f"{x!r} is not > 0"
    if spec.minimum is not None and x < spec.minimum:
        return f"{x!r} < minimum {spec.minimum!r}"
    if spec.maximum is not None and x > spec.maximum:
        return f"{x!r} > maximum {spec.maximum!r}"
    return None


def schema_violation(spec: ParamSpec, value: Any) -> str | None:
    """Why an *accepted* ``value`` breaks ``spec``'s declared bounds, or None.

    From the documented fields of :class:`ParamSpec` (kind, minimum/maximum
    inclusive, positive strict, length, choices): an independent check of what the
    loader let through, in the normalised form it returns (floats, lists of floats).
    """
    if spec.kind == "str":
        if not isinstance(value, str):
            return f"{value!r} is not a string"
        if spec.choices is not None and value not in spec.choices:
            return f"{value!r} is not one of {spec.choices}"
        return None
    if spec.kind == "bool":
        return None if type(value) is bool else f"{value!r} is not a bool"
    if spec.kind == "int":
        if type(value) is not int:
            return f"{value!r} is not an int"
        return _bounds_violation(spec, value)
    if spec.kind == "float":
        if type(value) is not float:
            return f"{value!r} is not a float"
        return _bounds_violation(spec, value)
    if not isinstance(value, list) or not all(type(x) is float for x in value):
        return f"{value!r} is not a list of floats"
    if spec.length is not None and len(value) != spec.length:
        return f"{len(value)} values, expected {spec.length}"
    for x in value:
        why = _bounds_violation(spec, x)
        if why is not None:
            return why
    return None


def _normalised(spec: ParamSpec, value: Any) -> Any:
    """``value`` as the loader returns an accepted one (floats for float kinds)."""
    if spec.kind == "float":
        return float(value)
    if spec.kind == "float_array":
        return [float(x) for x in value]
    return value


def _assert_within_schema(sf: Any, where: str) -> None:
    """Every value of every node section satisfies its ParamSpec."""
    bad = []
    for section, values in sf.sections.items():
        specs = specs_for(sf.model, section)
        for key, value in values.items():
            why = schema_violation(specs[key], value)
            if why is not None:
                bad.append(f"{section}.{key}: {why}")
    assert not bad, f"{where}: accepted, but outside the schema: {bad}"


def _assert_runnable(sf: Any, where: str) -> None:
    try:
        steps = sf.scenario.run.steps
        itf.period_ns(float(sf.sections["plant"]["rate"]))
    except Exception as exc:  # noqa: BLE001
        raise AssertionError(
            f"{where}: validated, but the run cannot be built: {type(exc).__name__}: {exc}"
        ) from None
    assert isinstance(steps, int) and steps >= 0


_MUTATION = itertools.count()


@HYP
@given(model=st.sampled_from(["fjm", "usv"]), data=st.data())
def test_mutated_scenario_validates_or_names_the_key(mutation_dir: Path, model, data) -> None:
    """One bad value at a random key: valid (and runnable) or ConfigError naming the key."""
    doc = copy.deepcopy(BASE[model])
    section = data.draw(st.sampled_from(sorted(doc)), label="section")
    params = _sec(doc, section)
    key = data.draw(st.sampled_from(sorted(params)), label="key")
    value = data.draw(bad_value, label="value")
    params[key] = value
    path = write(mutation_dir / f"mutant{next(_MUTATION)}.yaml", doc)
    try:
        sf = load_scenario(path)
    except ConfigError as exc:
        msg = str(exc)
        assert "\n" not in msg.strip(), msg
        assert str(path) in msg, msg
        if not (key == "model" and value in ("fjm", "usv")):
            assert key_named(msg, key), f"{section}.{key} = {value!r}: {msg}"
        return
    where = f"{section}.{key} = {value!r}"
    _assert_within_schema(sf, where)
    # the value kept is the one written (not a default put in its place)
    targets = sorted(sf.sections) if section == "/**" else [section.removeprefix("/**/")]
    for target in targets:
        spec = specs_for(sf.model, target)[key]
        assert sf.sections[target][key] == _normalised(spec, value), (where, target)
    _assert_runnable(sf, where)


@HYP
@given(model=st.sampled_from(["fjm", "usv"]), data=st.data())
def test_mutated_section_names_the_section(mutation_dir: Path, model, data) -> None:
    """A whole section replaced by something that is not ``{ros__parameters: {...}}``."""
    doc = copy.deepcopy(BASE[model])
    section = data.draw(st.sampled_from(sorted(doc)), label="section")
    doc[section] = data.draw(bad_section, label="body")
    path = write(mutation_dir / f"section{next(_MUTATION)}.yaml", doc)
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    msg = str(info.value)
    assert "\n" not in msg.strip() and str(path) in msg and f"{section}" in msg, msg


# --------------------------------------------------------------------------- param set


@pytest.fixture(scope="module")
def ros() -> Iterator[Any]:
    pytest.importorskip("rclpy")
    with ros_context(domain_id()) as ctx:
        yield ctx


_NODES = itertools.count()


def make_node(ctx: Any, model: str, section: str, services: bool = False) -> Any:
    from ums_control.ros.controller_node import ControllerNode
    from ums_control.ros.observer_node import ObserverNode

    sf = load_scenario(CONFIG / ("fjm_pbsmo_pbhsmc.yaml" if model == "fjm" else "usv_pbhsmc.yaml"))
    cls = ControllerNode if section == "controller" else ObserverNode
    name = f"{section}_cfgfz{os.getpid()}_{next(_NODES)}"
    return node_in_process(cls, ctx, name, sf.sections[section], services)


def snapshot(node: Any) -> dict[str, Any]:
    """Everything a parameter change could alter."""
    out = {
        "values": copy.deepcopy(node.config.values),
        "scenario": node.config.scenario,
        "params": node.parameters.current_values(),
    }
    if hasattr(node, "_scenario"):
        out["controller"] = node._scenario.controller
        out["watchdog"] = node._watchdog_timeout
    if hasattr(node, "observer"):
        out["observer"] = (node.observer.gains, node.observer.params, node.observer.estimate)
    return out


NAN, INF = math.nan, math.inf
BAD_SETS: list[tuple[str, str, str, Any]] = [
    ("fjm", "controller", "k1", -1.0),
    ("fjm", "controller", "k1", 0.0),
    ("fjm", "controller", "k1", NAN),
    ("fjm", "controller", "k1", INF),
    ("fjm", "controller", "k1", "fast"),
    ("fjm", "controller", "k1", [1.0, 2.0]),
    ("fjm", "controller", "k2", True),
    ("fjm", "controller", "phi", -0.1),
    ("fjm", "controller", "c", [4.5]),
    ("fjm", "controller", "c", [4.5, 5.0, 6.0]),
    ("fjm", "controller", "c", [NAN, 5.0]),
    ("fjm", "controller", "c", [-4.5, 5.0]),
    ("fjm", "controller", "c", 4.5),
    ("fjm", "controller", "lambda", ["a", "b"]),
    ("fjm", "controller", "effort_limit", -1.0),
    ("fjm", "controller", "watchdog_timeout", 0.0),
    ("fjm", "controller", "sigma", "cubic"),
    ("fjm", "controller", "type", "hsmc"),  # read-only
    ("fjm", "controller", "rate", 2000.0),  # read-only
    ("fjm", "controller", "model", "usv"),  # read-only
    ("fjm", "controller", "J", -0.5),
    ("fjm", "controller", "qos_depth", 0),
    ("fjm", "observer", "eta", [0.1, 0.2]),
    ("fjm", "observer", "mu", [0.2, -0.88, 0.12, 0.28]),
    ("fjm", "observer", "gamma", [INF, 0.1]),
    ("fjm", "observer", "initial_estimate", [0.0, 0.0, NAN, 0.0]),
    ("usv", "controller", "effort_limit", [1.0]),
    ("usv", "controller", "c", [1.0, 1.25]),
    ("usv", "controller", "k4", -100.0),
    ("usv", "controller", "m11", 0.0),
]


@pytest.fixture(scope="module")
def nodes(ros: Any) -> Iterator[dict[tuple[str, str], Any]]:
    made = {
        ("fjm", "controller"): make_node(ros, "fjm", "controller"),
        ("fjm", "observer"): make_node(ros, "fjm", "observer"),
        ("usv", "controller"): make_node(ros, "usv", "controller"),
    }
    try:
        yield made
    finally:
        for n in made.values():
            n.destroy_node()


@pytest.mark.ros
@pytest.mark.parametrize(
    ("model", "section", "name", "value"),
    BAD_SETS,
    ids=[f"{m}-{s}-{n}={v!r}" for m, s, n, v in BAD_SETS],
)
def test_set_parameters_refuses_bad_values(nodes, model, section, name, value) -> None:
    """``ros2 param set`` with a bad value: successful=False with a reason, state unchanged."""
    from rclpy.parameter import Parameter

    node = nodes[(model, section)]
    before = snapshot(node)
    (result,) = node.set_parameters([Parameter(name, value=value)])
    assert not result.successful, f"{name} = {value!r} accepted"
    assert result.reason.strip(), "no reason given"
    assert snapshot(node) == before


@pytest.mark.ros
def test_set_parameters_atomically_is_all_or_nothing(ros) -> None:
    """A valid and an invalid value together: refused, the valid one not applied either."""
    from rclpy.parameter import Parameter

    node = make_node(ros, "fjm", "controller")
    try:
        before = snapshot(node)
        result = node.set_parameters_atomically(
            [Parameter("k1", value=2.0), Parameter("k2", value=-1.0)]
        )
        assert not result.successful and result.reason
        assert snapshot(node) == before
        # the control case: a valid change is applied from the next sample
        (ok,) = node.set_parameters([Parameter("k1", value=2.0)])
        assert ok.successful, ok.reason
        assert node._scenario.controller.k1 == 2.0
    finally:
        node.destroy_node()


@pytest.mark.ros
def test_set_parameters_service_refuses_bad_values(ros) -> None:
    """The same through the node's ``set_parameters`` service (what ``ros2 param set`` calls)."""
    import rclpy
    from rcl_interfaces.srv import SetParameters
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    node = make_node(ros, "fjm", "controller", services=True)
    client_node = rclpy.create_node(
        f"cfgfz_client{os.getpid()}_{next(_NODES)}", context=ros, enable_rosout=False
    )
    ex = SingleThreadedExecutor(context=ros)
    ex.add_node(node)
    ex.add_node(client_node)
    try:
        client = client_node.create_client(
            SetParameters, f"{node.get_fully_qualified_name()}/set_parameters"
        )
        deadline = time.monotonic() + 10.0
        while not client.service_is_ready() and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        assert client.service_is_ready(), "set_parameters service not discovered"
        before = snapshot(node)
        bad = [
            Parameter("k1", value=-3.0),
            Parameter("c", value=[1.0, NAN]),
            Parameter("lambda", value=[0.47]),
            Parameter("alpha", value="big"),
            Parameter("rate", value=10.0),
        ]
        req = SetParameters.Request(parameters=[p.to_parameter_msg() for p in bad])
        future = client.call_async(req)
        ex.spin_until_future_complete(future, timeout_sec=10.0)
        response = future.result()
        assert response is not None, "no response from set_parameters"
        assert len(response.results) == len(bad)
        for p, r in zip(bad, response.results):
            assert not r.successful, f"{p.name} = {p.value!r} accepted"
            assert r.reason.strip(), f"{p.name}: no reason"
        assert snapshot(node) == before
    finally:
        ex.shutdown(timeout_sec=1.0)
        client_node.destroy_node()
        node.destroy_node()


SET_HYP = settings(
    max_examples=40, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)
ros_value = st.one_of(
    st.booleans(),
    st.integers(-(2**63), 2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -1.0, 1e308, 1e-308]),
    st.text(max_size=6),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=1, max_size=6),
    st.lists(st.floats(0.01, 10.0), min_size=1, max_size=6),
    st.lists(st.integers(-5, 5), min_size=1, max_size=5),
    st.lists(st.text(max_size=3), min_size=1, max_size=3),
)


@pytest.mark.ros
@SET_HYP
@given(data=st.data())
def test_set_parameters_fuzz(ros, data) -> None:
    """Any value for any declared parameter: refused (state unchanged) or valid; never raises."""
    from rclpy.parameter import Parameter

    node = make_node(ros, "fjm", "controller")
    try:
        name = data.draw(st.sampled_from(sorted(node.parameters.current_values())), label="name")
        value = data.draw(ros_value, label="value")
        before = snapshot(node)
        (result,) = node.set_parameters([Parameter(name, value=value)])
        if not result.successful:
            assert result.reason.strip()
            assert snapshot(node) == before
            return
        assert_accepted_value_applies(node, name, value)
    finally:
        node.destroy_node()


_GAIN_FIELD = {"type": "kind", "lambda": "lam"}
"""Controller parameter → FJMControllerGains field, where the names differ."""


def assert_accepted_value_applies(node: Any, name: str, value: Any) -> None:
    """An accepted ``set_parameters`` value: within its bounds, and in use.

    Schema parameters satisfy :func:`schema_violation` and reach what the controller
    computes with (its gains, model parameters or watchdog timeout); ROS-only ones
    their rows' minimum/maximum/choices (:func:`ums_control.params.node_specs`).
    """
    schema = specs_for("fjm", "controller")
    ros_only = node_specs("fjm", "controller")
    where = f"{name} = {value!r} accepted"
    if name in schema:
        spec = schema[name]
        why = schema_violation(spec, node.config.values[name])
        assert why is None, f"{where}, outside the schema: {why}"
        want = _normalised(spec, value)
        assert node.config.values[name] == want, where
        scn = node._scenario
        if name == "watchdog_timeout":
            used = node._watchdog_timeout
        elif hasattr(scn.params, name):
            used = getattr(scn.params, name)
        else:
            used = getattr(scn.controller, _GAIN_FIELD.get(name, name))
        assert (list(used) if isinstance(used, tuple) else used) == want, (where, used)
    elif name in ros_only:
        p = ros_only[name]
        got = node.config.ros[name]
        assert got == value, (where, got)
        if isinstance(got, (int, float)) and not isinstance(got, bool):
            assert _bounds_violation(p, float(got)) is None, (where, p)
        if p.choices is not None:
            assert got in p.choices, (where, p.choices)
