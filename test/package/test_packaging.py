"""The package installs where ``ros2 run`` looks (ament_python layout, docs/design.md §7).

* ``colcon build`` of a snapshot of the repository into a temporary install base:
  the node wrappers land in ``lib/ums_control/`` (executable), the ament index
  marker and the scenario files in ``share/``; the wrappers run from the install
  (``--help``, and a short lock-step run of the three executables found the way
  ``ros2 run`` finds them: ``get_package_prefix('ums_control')`` on
  ``AMENT_PREFIX_PATH``).
* a non-editable ``pip install`` into a temporary ``--prefix`` yields the same
  layout (``lib/ums_control/plant_node``, ``share/ums_control/config/*.yaml``).
* in both, ``lib/ums_control/`` holds the four node executables and nothing else
  (``ros2 pkg executables`` lists each node once; the console scripts are in
  ``bin/``), and the executables run with the interpreter the package was
  installed into even when the first ``python3`` on ``PATH`` is another one.

The builds run on a copy of the tree, so they never write ``build/`` or
``*.egg-info`` into the working tree.
"""

from __future__ import annotations

import importlib.util
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from _repo import REPO

NODES = ("plant_node", "observer_node", "controller_node", "recorder_node")
PYVER = f"python{sys.version_info.major}.{sys.version_info.minor}"
VENV_BIN = Path(sys.executable).parent

pytestmark = pytest.mark.slow


def test_every_node_has_its_module() -> None:
    """Each wrapper of NODES has its module: a missing one fails, it is never dropped."""
    missing = [n for n in NODES if not (REPO / "ums_control" / "ros" / f"{n}.py").is_file()]
    assert not missing, f"node modules missing from ums_control/ros: {missing}"


def _snapshot(dst: Path) -> Path:
    shutil.copytree(
        REPO,
        dst,
        ignore=shutil.ignore_patterns(
            ".venv", ".git", "build", "install", "log", "out", "__pycache__", ".*_cache",
            ".hypothesis", "*.egg-info", "bags",
        ),
    )  # fmt: skip
    return dst


def _clean_env(**extra: str) -> dict[str, str]:
    """This environment without the repository on PYTHONPATH; the venv first on PATH."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PATH"] = os.pathsep.join([str(VENV_BIN), env.get("PATH", "")])
    env.update(extra)
    return env


def _run(cmd: list[str], timeout: float, **kw: object) -> subprocess.CompletedProcess[str]:
    return subprocess.run(  # type: ignore[call-overload, no-any-return]
        [str(c) for c in cmd], capture_output=True, text=True, timeout=timeout, **kw
    )


@pytest.fixture(scope="module")
def colcon_install(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``colcon build`` of a repository snapshot; returns the install base."""
    colcon = VENV_BIN / "colcon"
    if not colcon.exists():
        pytest.skip("colcon is not installed in this environment")
    root = tmp_path_factory.mktemp("colcon")
    src = _snapshot(root / "src")
    p = _run(
        [
            colcon, "--log-base", root / "log", "build", "--paths", src,
            "--build-base", root / "build", "--install-base", root / "install",
        ],
        timeout=600,
        cwd=root,
        env=_clean_env(),
    )  # fmt: skip
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    return root / "install"


CONSOLE_SCRIPTS = (
    "ums-control",
    "ums-plant-node",
    "ums-observer-node",
    "ums-controller-node",
    "ums-recorder-node",
)


def _check_executables(prefix: Path) -> None:
    """lib/ums_control holds exactly the node executables; the console scripts are in bin."""
    libexec = prefix / "lib" / "ums_control"
    assert {p.name for p in libexec.iterdir()} == set(NODES)
    for name in NODES:
        exe = libexec / name
        assert exe.is_file(), exe
        assert os.access(exe, os.X_OK), f"{exe} is not executable"
    for name in CONSOLE_SCRIPTS:
        assert os.access(prefix / "bin" / name, os.X_OK), prefix / "bin" / name


def _foreign_python_first(tmp_path: Path) -> str:
    """A PATH whose first ``python3``/``python`` is a stub that exits with 97."""
    stubs = tmp_path / "stubs"
    stubs.mkdir()
    for name in ("python3", "python", PYVER):
        stub = stubs / name
        stub.write_text("#!/bin/sh\necho 'stub python on PATH' >&2\nexit 97\n")
        stub.chmod(0o755)
    return os.pathsep.join([str(stubs), os.environ.get("PATH", "")])


def _check_foreign_python(prefix: Path, tmp_path: Path) -> None:
    env = _install_env(prefix)
    env["PATH"] = _foreign_python_first(tmp_path)
    for name in NODES:
        p = _run([prefix / "lib" / "ums_control" / name, "--help"], 60, cwd=tmp_path, env=env)
        assert p.returncode == 0, f"{name}: exit {p.returncode}: {p.stderr[-2000:]}"
        assert p.stdout.startswith("usage:"), p.stdout


def test_colcon_layout(colcon_install: Path) -> None:
    """Executables in lib/ums_control, ament index marker, shared scenario files."""
    prefix = colcon_install / "ums_control"
    _check_executables(prefix)
    marker = prefix / "share" / "ament_index" / "resource_index" / "packages" / "ums_control"
    assert marker.is_file()
    assert (prefix / "share" / "ums_control" / "package.xml").is_file()
    shipped = {p.name for p in (prefix / "share" / "ums_control" / "config").glob("*.yaml")}
    assert shipped == {p.name for p in (REPO / "config").glob("*.yaml")}
    assert (prefix / "share" / "ums_control" / "mjcf" / "fjm.xml").is_file()  # MuJoCo model
    assert (
        prefix / "lib" / PYVER / "site-packages" / "ums_control" / "interface" / "stamps.py"
    ).is_file()


def _install_env(prefix: Path, **extra: str) -> dict[str, str]:
    return _clean_env(
        PYTHONPATH=str(prefix / "lib" / PYVER / "site-packages"),
        AMENT_PREFIX_PATH=os.pathsep.join([str(prefix), sys.prefix]),
        **extra,
    )


@pytest.mark.ros
def test_colcon_executables_ignore_python_on_path(colcon_install: Path, tmp_path: Path) -> None:
    """The colcon-installed executables run although ``python3`` on PATH is another one."""
    _check_foreign_python(colcon_install / "ums_control", tmp_path)


@pytest.mark.ros
def test_colcon_executables_run_like_ros2_run(colcon_install: Path, tmp_path: Path) -> None:
    """``ros2 run``'s lookup finds the installed wrappers, which run from the install."""
    prefix = colcon_install / "ums_control"
    env = _install_env(prefix)
    probe = _run(
        [
            sys.executable,
            "-c",
            "import ums_control, ament_index_python as a; from ums_control.config import "
            "resolve_scenario as r; print(a.get_package_prefix('ums_control')); "
            "print(ums_control.__file__); print(r('fjm_smo_hsmc'))",
        ],
        timeout=60,
        cwd=tmp_path,
        env=env,
    )
    assert probe.returncode == 0, probe.stderr
    found, module, scenario = probe.stdout.split()
    assert Path(found) == prefix
    assert Path(module).is_relative_to(prefix), "imported the source tree, not the install"
    assert Path(scenario).is_relative_to(prefix / "share" / "ums_control" / "config")
    libexec = Path(found) / "lib" / "ums_control"
    for name in NODES:
        p = _run([libexec / name, "--help"], timeout=60, cwd=tmp_path, env=env)
        assert p.returncode == 0, p.stderr
        assert p.stdout.startswith("usage:"), p.stdout
    # A short lock-step run of the installed executables with an installed scenario.
    params = tmp_path / "short.yaml"
    params.write_text("plant:\n  ros__parameters:\n    duration: 0.05\n    exit_on_done: true\n")
    args = ["--ros-args", "--params-file", scenario, "--params-file", params]
    procs = {
        n: subprocess.Popen(
            [str(a) for a in (libexec / n, *args)],
            cwd=tmp_path,
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
        )
        for n in ("observer_node", "controller_node", "plant_node")
    }
    try:
        plant = procs["plant_node"]
        rc = plant.wait(timeout=90)
        assert rc == 0, plant.stderr.read().decode() if plant.stderr else ""
        for n in ("observer_node", "controller_node"):
            assert procs[n].poll() is None, f"{n} exited early"
            procs[n].send_signal(signal.SIGINT)
            assert procs[n].wait(timeout=20) == 0
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
                p.wait()


def _can_build_without_isolation() -> bool:
    """A wheel can be built offline: ``wheel`` installed or setuptools >= 70.1."""
    if importlib.util.find_spec("wheel") is not None:
        return True
    try:
        import setuptools

        major, minor = (int(x) for x in setuptools.__version__.split(".")[:2])
    except (ImportError, ValueError):
        return False
    return (major, minor) >= (70, 1)


@pytest.fixture(scope="module")
def pip_prefix(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``pip install --no-deps`` (non-editable) of a snapshot into a temporary prefix.

    ``--no-build-isolation`` when this environment can build a wheel by itself;
    otherwise pip fetches setuptools/wheel for an isolated build from its index.
    """
    root = tmp_path_factory.mktemp("pip")
    src = _snapshot(root / "src")
    # --ignore-installed: without it pip uninstalls the venv's own (editable) ums_control
    # before installing into the prefix, which would break the console scripts of `make`.
    cmd = [
        sys.executable, "-m", "pip", "install", "--no-deps", "--ignore-installed",
        "--prefix", root / "prefix",
    ]  # fmt: skip
    if _can_build_without_isolation():
        cmd.append("--no-build-isolation")
    p = _run([*cmd, src], timeout=600, cwd=root, env=_clean_env(PIP_NO_INPUT="1"))
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    return root / "prefix"


def test_pip_install_layout(pip_prefix: Path, tmp_path: Path) -> None:
    """A wheel install puts the wrappers and scenario files where ament looks."""
    _check_executables(pip_prefix)
    configs = {p.name for p in (pip_prefix / "share" / "ums_control" / "config").glob("*.yaml")}
    assert configs == {p.name for p in (REPO / "config").glob("*.yaml")}
    marker = pip_prefix / "share" / "ament_index" / "resource_index" / "packages" / "ums_control"
    assert marker.is_file()
    probe = _run(
        [
            sys.executable,
            "-c",
            "import ament_index_python as a; print(a.get_package_prefix('ums_control'))",
        ],
        timeout=60,
        cwd=tmp_path,
        env=_install_env(pip_prefix),
    )
    assert probe.returncode == 0, probe.stderr
    assert Path(probe.stdout.strip()) == pip_prefix
    mjcf = pip_prefix / "share" / "ums_control" / "mjcf" / "fjm.xml"
    code = "from ums_control.core import mujoco_fjm; print(mujoco_fjm.mjcf_path())"
    found = _run(
        [sys.executable, "-c", code], timeout=60, cwd=tmp_path, env=_install_env(pip_prefix)
    )
    assert found.returncode == 0, found.stderr
    assert Path(found.stdout.strip()) == mjcf  # the MuJoCo model is found in the install


@pytest.mark.ros
def test_pip_executables_ignore_python_on_path(pip_prefix: Path, tmp_path: Path) -> None:
    """The pip-installed executables run although ``python3`` on PATH is another one."""
    _check_foreign_python(pip_prefix, tmp_path)
