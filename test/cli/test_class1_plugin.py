"""A class-(1) system in Python code, registered by an installed package (issue 27, item 4).

The plug-in of ``test/support/plugin_package`` (the two-mass benchmark as code) is made an
installed distribution by a ``*.dist-info`` with its ``entry_points.txt``
(``_plugin.install_plugin``), which ``importlib.metadata`` reads like pip's:

* ``ums-control simulate`` of a file naming it (``model: twomass_code``, no ``system``
  block), in a child process that finds it only through that distribution, runs it and
  equals the same plant written as expressions (``config/twomass_pbsmo_pbhsmc.yaml``)
  to rounding, with its disturbance d2 and the nominal model;
* a plug-in's file is checked as a class-(1) file is: a ``system.*`` key is unknown, the
  true values must match its constants, the reference is its own (no commanded one); a
  plug-in that does not take its arguments is one line naming it;
* the Jacobian of the gain check by central differences equals the analytic one.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from _plugin import NAME, SCENARIO, child_env, installed
from _repo import REPO

from ums_control.config import load_scenario
from ums_control.core.simulate import simulate
from ums_control.systems import ConfigError, class1_plugin, system_for

EXPRESSIONS = REPO / "config" / "twomass_pbsmo_pbhsmc.yaml"


def test_simulate_runs_an_installed_plugin_as_its_expression_file(tmp_path: Path) -> None:
    out = tmp_path / "run.npz"
    with installed(tmp_path / "site") as paths:
        proc = subprocess.run(
            [sys.executable, "-m", "ums_control.cli", "simulate", str(SCENARIO), "--duration",
             "3", "--disturbance", "nominal", "--out", str(out), "-q"],
            env=child_env(paths), capture_output=True, text=True, timeout=120,
        )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    run = np.load(out)
    ref = simulate(load_scenario(EXPRESSIONS).scenario, duration=3.0, disturbance="nominal")
    assert len(ref.signals["t"]) == 3001
    assert float(np.max(np.abs(ref.signals["u"]))) > 0.1  # it did something
    for k, v in ref.signals.items():  # hand-written numpy vs lambdified SymPy: rounding only
        np.testing.assert_allclose(run[k], v, rtol=0, atol=1e-12, err_msg=k)


def test_a_plugins_file_is_checked_as_a_class1_file(tmp_path: Path) -> None:
    raw = yaml.safe_load(SCENARIO.read_text(encoding="utf-8"))
    with installed(tmp_path / "site"):
        assert system_for(NAME).title == "Two masses (code)"
        scn = load_scenario(SCENARIO).scenario
        assert scn.system == NAME and scn.model.constants == ("k", "m1", "m2")
        bad = dict(raw)
        bad["/**"] = {"ros__parameters": {**raw["/**"]["ros__parameters"], "system": {"f1": "0"}}}
        path = tmp_path / "with_system.yaml"
        path.write_text(yaml.safe_dump(bad), encoding="utf-8")
        with pytest.raises(ConfigError, match=r"system\.f1") as info:
            load_scenario(path)
        assert "\n" not in str(info.value)
        raw["/**/plant"]["ros__parameters"]["true_values"] = [1.0, 1.0]
        path.write_text(yaml.safe_dump(raw), encoding="utf-8")
        with pytest.raises(ConfigError, match=r"true_values: 2 values for 3 constants"):
            load_scenario(path)
        # it follows its own x3d only: its x1d is a function of t, nothing relates it to a
        # commanded x3d (docs/design.md §1.4)
        raw["/**/plant"]["ros__parameters"]["true_values"] = [1.0, 1.0, 1.0]
        raw["/**/controller"]["ros__parameters"]["reference_source"] = "setpoint"
        path.write_text(yaml.safe_dump(raw), encoding="utf-8")
        with pytest.raises(ConfigError, match=r"controller\.reference_source: 'setpoint': .*x1d"):
            load_scenario(path)


def _zero(*args: float) -> float:
    return 0.0


def _ref(t: float, c: float) -> tuple[float, float, float]:
    return 0.1 * np.sin(t), 0.1 * np.cos(t), -0.1 * np.sin(t)


def test_a_plugin_that_does_not_take_its_arguments_is_one_line() -> None:
    with pytest.raises(ConfigError) as info:  # f1 of four states and no constant
        class1_plugin(
            "toy", constants=("c",), values=(1.0,), f1=lambda x1, x2, x3, x4: 0.0, g=_zero,
            f2=_zero, x3d=_ref, x1d=_ref,
        )  # fmt: skip
    text = str(info.value)
    assert (
        "\n" not in text and text.startswith("class-(1) plug-in 'toy': ") and "TypeError" in text
    )


def _swing(t: float, c: float) -> tuple[float, float, float]:
    return np.sin(t), np.cos(t), -np.sin(t)


def test_the_gain_checks_jacobian_by_differences_is_the_analytic_one() -> None:
    def exact(x1: float, x2: float, x3: float, x4: float, c: float) -> tuple[float, ...]:
        one = np.ones_like(x1)
        return (0 * one, -c * one, 0 * one, 0 * one,
                x3**2 * one, 0 * one, -c * np.cos(x3) + 2 * x1 * x3, 0 * one)  # fmt: skip

    t = np.linspace(0.0, 7.0, 71)
    from ums_control.core.class1_code import Class1Code

    base = dict(name="p", constants=("c",), values=(2.0,), x3d=_swing, x1d=_swing,
                f1=lambda x1, x2, x3, x4, c: -c * x2, g=lambda x1, x2, x3, x4, c: 1.0,
                f2=lambda x1, x2, x3, x4, c: -c * np.sin(x3) + x1 * x3**2)  # fmt: skip
    by_differences = Class1Code(**base).jacobian(t)  # type: ignore[arg-type]
    analytic = Class1Code(**base, jacobian_fn=exact).jacobian(t)  # type: ignore[arg-type]
    assert np.ptp(analytic[1][2]) > 1.0  # ∂f2/∂x3 varies along the reference
    for rows_n, rows_a in zip(by_differences, analytic):
        for n, a in zip(rows_n, rows_a):
            np.testing.assert_allclose(n, a, rtol=0, atol=1e-8)
