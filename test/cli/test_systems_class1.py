"""``model: class1`` offline: the FJM as expressions equals ``model: fjm`` (design: issue 27).

``config/fjm_class1.yaml`` is Eq. 48 and Table 1 written as a system of class (1); with
the same gains and the nominal disturbance, ``ums-control simulate`` of it gives the
numbers of ``fjm_pbsmo_pbhsmc.yaml`` to ≤ 1e-9 over 30 s (the two evaluate the same
expressions in a different order, so not bit for bit), and ``--out`` holds docs/design.md §9's
names. A bad file is one line naming the file and the key, exit 2.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from _repo import REPO

from ums_control.config import ConfigError, load_scenario
from ums_control.core.class1_sim import CLASS1_SIGNALS
from ums_control.core.simulate import simulate
from ums_control.systems import system_for

CONFIG = REPO / "config"
FILE = CONFIG / "fjm_class1.yaml"
AS_FJM = {
    "x1": "q_m", "x2": "dq_m", "x3": "q_l", "x4": "dq_l",
    "x1_hat": "q_m_hat", "x2_hat": "dq_m_hat", "x3_hat": "q_l_hat", "x4_hat": "dq_l_hat",
    "u": "u", "S": "S", "x1d": "q_m_ref", "x3d": "q_l_ref",
}  # fmt: skip
SPEC_NAMES = {"t", *AS_FJM}


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(CONFIG.parent)}
    return subprocess.run(
        [sys.executable, "-m", "ums_control.cli", *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
        check=False,
    )


def _edited(tmp_path: Path, section: str, key: str, value: object) -> Path:
    doc = yaml.safe_load(FILE.read_text(encoding="utf-8"))
    params = doc[section]["ros__parameters"]
    if key.startswith("system."):
        params["system"][key.removeprefix("system.")] = value
    else:
        params[key] = value
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    return path


def test_class1_is_a_registered_system_that_runs_offline_and_on_the_nodes() -> None:
    system = system_for("class1")
    assert system.has_observer and system.runs_on_nodes and system.runs_in_studies
    assert system.required_signals == CLASS1_SIGNALS  # the description imports no SymPy
    sf = load_scenario(FILE)
    assert sf.model == "class1" and sf.scenario.model.constants[3] == "K"
    assert sf.scenario.true_values == sf.scenario.model.values


@pytest.mark.slow
def test_fjm_as_expressions_equals_model_fjm_over_30_s(tmp_path: Path) -> None:
    want = simulate(load_scenario("fjm_pbsmo_pbhsmc").scenario, disturbance="nominal")
    out = tmp_path / "run.npz"
    res = _cli("simulate", str(FILE), "--disturbance", "nominal", "--out", str(out), "--quiet")
    assert res.returncode == 0, res.stderr
    with np.load(out) as z:
        got = {k: z[k] for k in z.files}
    assert SPEC_NAMES <= set(got)
    assert got["t"].shape == want.signals["t"].shape == (30001,)
    assert np.max(np.abs(want.signals["q_l"])) > 0.5  # the loop tracks something
    for name, fjm_name in AS_FJM.items():
        ref = np.asarray(want.signals[fjm_name])
        err = float(np.max(np.abs(got[name] - ref) / np.maximum(np.abs(ref), 1.0)))
        assert err <= 1e-9, (name, err)


@pytest.mark.parametrize(
    ("section", "key", "value", "message"),
    [
        ("/**", "system.f1", "x1.real", "/**.system.f1: attribute access is not allowed"),
        ("/**", "system.g", "__import__('os')", "/**.system.g: function '__import__'"),
        ("/**", "system.values", [1.0, 2.0], "/**.system.values: 2 values for 7 constants"),
        ("/**/plant", "d1", "x1 + t", "plant.d1:"),
        ("/**/plant", "true_values", [1.0], "plant.true_values: 1 values for 7 constants"),
        ("/**/plant", "joint_names", "motor", "joint_names: expected a list of strings"),
        ("/**", "system.x3d", "asin(2*sin(t))", "leaves its domain at t = "),
    ],
)
def test_a_bad_class1_file_is_one_line_naming_file_and_key(
    tmp_path: Path, section: str, key: str, value: object, message: str
) -> None:
    path = _edited(tmp_path, section, key, value)
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    text = str(info.value)
    assert "\n" not in text and text.startswith(str(path)) and message in text, text


def test_the_cli_refuses_a_bad_expression_with_exit_2(tmp_path: Path) -> None:
    path = _edited(tmp_path, "/**", "system.f2", "x1.__class__")
    res = _cli("simulate", str(path), "--duration", "0.01")
    assert res.returncode == 2
    assert res.stderr.count("\n") == 1 and "/**.system.f2:" in res.stderr, res.stderr


def test_beta_may_be_negative_for_class1_only(tmp_path: Path) -> None:
    sf = load_scenario(_edited(tmp_path, "/**/controller", "beta", -3.0))
    assert sf.scenario.controller.beta == -3.0
    doc = yaml.safe_load((CONFIG / "fjm_pbsmo_pbhsmc.yaml").read_text(encoding="utf-8"))
    doc["/**/controller"]["ros__parameters"]["beta"] = -3.0
    (tmp_path / "fjm.yaml").write_text(yaml.safe_dump(doc), encoding="utf-8")
    with pytest.raises(ConfigError, match="controller.beta"):
        load_scenario(tmp_path / "fjm.yaml")
