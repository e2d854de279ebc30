"""Damaged bags: a clear one-line error or an explicit "incomplete", never wrong numbers.

A valid FJM bag is written with :class:`ums_control.bag.BagWriter` (the offline
closed loop of ``fjm_pbsmo_pbhsmc`` as the nodes would publish it) and then
damaged: garbage MCAP, MCAP cut in half, no ``metadata.yaml``, an empty directory,
a broken record length, a broken message, ... For each:

* :func:`ums_control.analysis.run_files.load_run` and
  :func:`ums_control.analysis.report.report` raise BagError or ValueError with a one-line
  message naming the bag;
* ``python -m ums_control.cli report BAG`` exits 2 with one ``error: ...`` line and
  no traceback;
* ``python -m ums_control.cli replay BAG`` exits non-zero with a one-line error and
  no traceback.

Hypothesis damages the valid bag at random (bytes flipped, zeroed, replaced,
inserted, file cut) and asserts the README's promise: ``load_run`` of the damaged
bag, and of what :func:`~ums_control.bag.recover_mcap` salvages from it, either
raises a one-line BagError / ValueError naming the bag, or returns a run flagged
``meta["incomplete"]`` whose every recorded value equals the undamaged bag's, or
returns exactly the undamaged bag's numbers. Before the MCAP CRCs were written and
checked, about 6 % of such damaged bags loaded silently with wrong numbers (shorter
signals, changed ``u``, reference, ``u_raw``).

Each of the three CRCs the reader checks has a case that only it catches: one
value changed inside a chunk (the data-section CRC recomputed to match), one digit
of the ``ums_control`` metadata record in the data section (outside every chunk), a
time stamp of the summary's Statistics record. Each damage parses: with that one
CRC field set to 0 ("not stored") the file loads, so nothing but the CRC check can
name the damage; with the CRC stored, ``load_run`` fails with "CRC mismatch in the
<region>".

A run flagged incomplete carries the reasons into every report (``metrics.json``,
``table.md``, ``report.md``, an ``incomplete: ...`` line of ``ums-control report``)
and into ``reobserve``.
"""

from __future__ import annotations

import itertools
import json
import os
import random
import shutil
import struct
import subprocess
import sys
import tempfile
import zlib
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from _procs import message_lines, run_many
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ums_control import interface as itf
from ums_control.analysis import report, run_files
from ums_control.bag import BagError, BagWriter, recover_mcap
from ums_control.config import load_scenario, scenario_parameters
from ums_control.core.sim_result import SimResult
from ums_control.core.simulate import simulate

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["ROS_LOG_DIR"] = tempfile.mkdtemp(prefix="ums_bad_bags_roslog_")
MAGIC = b"\x89MCAP0\r\n"


# --------------------------------------------------------------------------- a valid bag


def _typestore_types() -> Any:
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY).types


def write_fjm_bag(path: Path, samples: int = 50, flush_every: int = 0) -> Path:
    """The offline closed loop written as the recorder writes a lock-step FJM run.

    ``flush_every`` > 0 closes an MCAP chunk every that many samples (the recorder's
    periodic flush), so a torn file can be partly salvaged.
    """
    types = _typestore_types()
    sf = load_scenario("fjm_pbsmo_pbhsmc")
    res = simulate(sf.scenario, duration=samples * sf.scenario.run.dt)
    s = res.signals
    dt = sf.scenario.run.dt
    dt_ns = itf.period_ns(float(sf.sections["plant"]["rate"]))

    def joint_state() -> Any:
        return types["sensor_msgs/msg/JointState"](
            header=types["std_msgs/msg/Header"](
                stamp=types["builtin_interfaces/msg/Time"](sec=0, nanosec=0), frame_id=""
            ),
            name=[],
            position=np.zeros(0),
            velocity=np.zeros(0),
            effort=np.zeros(0),
        )

    def multi_array() -> Any:
        return types["std_msgs/msg/Float64MultiArray"](
            layout=types["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0),
            data=np.zeros(0),
        )

    def dim() -> Any:
        return types["std_msgs/msg/MultiArrayDimension"](label="", size=0, stride=0)

    def status_value(field: str, k: int) -> float:
        if field == "t":
            return k * dt
        name = status_of.get(field, field)  # e1..e4 are not simulator signals
        return float(s[name][k]) if name in s else 0.0

    state_names = ("q_m", "dq_m", "q_l", "dq_l")
    status_of = {"x1d": "q_m_ref", "x2d": "dq_m_ref", "x3d": "q_l_ref", "x4d": "dq_l_ref"}
    params = scenario_parameters(sf)
    params["run"] = {"mode": "lockstep", "namespace": "/", "samples_expected": samples + 1}
    with BagWriter(path, parameters=params, description="test bag") as w:
        js = w.add_topic("/" + itf.TOPIC_JOINT_STATES, itf.MSG_JOINT_STATE)
        gt = w.add_topic("/" + itf.TOPIC_GROUND_TRUTH, itf.MSG_JOINT_STATE)
        est = w.add_topic("/" + itf.TOPIC_ESTIMATE, itf.MSG_JOINT_STATE)
        status = w.add_topic("/" + itf.TOPIC_STATUS, itf.MSG_FLOAT64_MULTI_ARRAY)
        cmd = w.add_topic("/" + itf.TOPIC_EFFORT_COMMANDS, itf.MSG_FLOAT64_MULTI_ARRAY)
        u_prev = 0.0
        for k in range(len(s["t"])):
            ns = k * dt_ns
            m = joint_state()
            itf.fill_measurement(m, k, dt_ns, float(s["q_m"][k]), float(s["q_l"][k]), u_prev)
            w.write_message(js, ns, m)
            m = joint_state()
            itf.fill_ground_truth(m, k, dt_ns, [float(s[n][k]) for n in state_names], u_prev)
            w.write_message(gt, ns, m)
            m = joint_state()
            itf.fill_estimate(m, k, dt_ns, [float(s[n + "_hat"][k]) for n in state_names])
            w.write_message(est, ns, m)
            m = multi_array()
            row = [status_value(f, k) for f in itf.FJM_STATUS_FIELDS]
            itf.fill_status(m, itf.FJM_STATUS_FIELDS, row, dim)
            w.write_message(status, ns, m)
            m = multi_array()
            u_prev = float(s["u"][k])
            itf.fill_effort_command(m, u_prev)
            w.write_message(cmd, ns, m)
            if flush_every and (k + 1) % flush_every == 0:
                w.flush()
    return path


@pytest.fixture(scope="module")
def bag_root() -> Iterator[Path]:
    with tempfile.TemporaryDirectory(prefix="ums_bad_bags_") as d:
        yield Path(d)


@pytest.fixture(scope="module")
def good_bag(bag_root: Path) -> Path:
    bag = write_fjm_bag(bag_root / "good")
    run = run_files.load_run(bag)  # the undamaged bag is a valid run
    assert run.model == "fjm" and len(run.signals["t"]) == 51
    return bag


def _mcap(bag: Path) -> Path:
    (f,) = bag.glob("*.mcap")
    return f


# --------------------------------------------------------------------------- damage


def _records(b: bytes | bytearray, start: int, end: int) -> list[tuple[int, int, int]]:
    """(offset, opcode, length) of the MCAP records in b[start:end]."""
    out = []
    off = start
    while off + 9 <= end:
        op = b[off]
        ln = struct.unpack_from("<Q", b, off + 1)[0]
        out.append((off, op, ln))
        off += 9 + ln
        if op == 0x0F:  # DataEnd
            break
    return out


def _message_records(b: bytes | bytearray) -> list[int]:
    """Offsets of the Message records (top level or inside uncompressed chunks)."""
    out = []
    for off, op, _ in _records(b, len(MAGIC), len(b) - len(MAGIC)):
        if op == 0x05:
            out.append(off)
        elif op == 0x06:  # Chunk: start, end, size, crc, compression, records
            body = off + 9
            clen = struct.unpack_from("<I", b, body + 28)[0]
            comp = bytes(b[body + 32 : body + 32 + clen])
            if comp:
                continue
            rl_off = body + 32 + clen
            rl = struct.unpack_from("<Q", b, rl_off)[0]
            out += [o for o, op2, _ in _records(b, rl_off + 8, rl_off + 8 + rl) if op2 == 0x05]
    return out


def _garbage(d: Path) -> None:
    _mcap(d).write_bytes(random.Random(0).randbytes(5000))


def _garbage_with_magic(d: Path) -> None:
    _mcap(d).write_bytes(MAGIC + random.Random(1).randbytes(5000) + MAGIC)


def _truncate_half(d: Path) -> None:
    f = _mcap(d)
    b = f.read_bytes()
    f.write_bytes(b[: len(b) // 2])


def _truncate_to_magic(d: Path) -> None:
    _mcap(d).write_bytes(MAGIC)


def _empty_mcap(d: Path) -> None:
    _mcap(d).write_bytes(b"")


def _no_metadata(d: Path) -> None:
    (d / "metadata.yaml").unlink()


def _empty_dir(d: Path) -> None:
    for p in d.iterdir():
        p.unlink()


def _garbage_metadata(d: Path) -> None:
    (d / "metadata.yaml").write_text("{[", encoding="utf-8")


def _metadata_not_a_bag(d: Path) -> None:
    (d / "metadata.yaml").write_text("a: 1\n", encoding="utf-8")


def _no_mcap(d: Path) -> None:
    _mcap(d).unlink()


def _patch_message(d: Path, patch: Callable[[bytearray, int], None]) -> None:
    f = _mcap(d)
    b = bytearray(f.read_bytes())
    msgs = _message_records(b)
    assert msgs, "no message records found"
    patch(b, msgs[len(msgs) // 2])
    f.write_bytes(bytes(b))


def _record_length(d: Path) -> None:
    """A message record claims 2**63 bytes (magic and footer intact)."""
    _patch_message(d, lambda b, off: struct.pack_into("<Q", b, off + 1, 2**63))


def _cdr_header(d: Path) -> None:
    """A message's CDR encapsulation header garbled (record structure intact)."""

    def patch(b: bytearray, off: int) -> None:
        data = off + 9 + 2 + 4 + 8 + 8  # channel id, sequence, log time, publish time
        b[data : data + 4] = b"\x07\x07\x07\x07"

    _patch_message(d, patch)


DAMAGES: dict[str, Callable[[Path], None]] = {
    "garbage-mcap": _garbage,
    "garbage-with-magic": _garbage_with_magic,
    "truncated-half": _truncate_half,
    "truncated-to-magic": _truncate_to_magic,
    "empty-mcap": _empty_mcap,
    "no-metadata": _no_metadata,
    "empty-dir": _empty_dir,
    "garbage-metadata": _garbage_metadata,
    "metadata-not-a-bag": _metadata_not_a_bag,
    "mcap-missing": _no_mcap,
    "record-length": _record_length,
    "cdr-header": _cdr_header,
}


@pytest.fixture(scope="module")
def damaged(good_bag: Path, bag_root: Path) -> dict[str, Path]:
    out = {}
    for name, fn in DAMAGES.items():
        d = bag_root / name
        shutil.copytree(good_bag, d)
        fn(d)
        out[name] = d
    return out


def check_error(exc: BaseException, bag: Path) -> None:
    msg = str(exc)
    assert isinstance(exc, (BagError, ValueError)), f"{type(exc).__name__}: {msg}"
    assert msg.strip() and "\n" not in msg.strip(), f"not one line: {msg!r}"
    assert str(bag) in msg, f"the bag {bag} is not named: {msg!r}"


@pytest.mark.parametrize("case", sorted(DAMAGES))
def test_load_run_raises_one_line_error(damaged: dict[str, Path], case: str) -> None:
    """load_run(damaged bag): BagError or ValueError, one line, naming the bag."""
    bag = damaged[case]
    with pytest.raises(Exception) as info:  # noqa: PT011 - the type is checked below
        run_files.load_run(bag)
    check_error(info.value, bag)


@pytest.mark.parametrize("case", ["garbage-mcap", "truncated-half", "record-length"])
def test_load_run_of_the_mcap_file_itself(damaged: dict[str, Path], case: str) -> None:
    """The .mcap file inside a damaged bag given instead of the directory."""
    f = _mcap(damaged[case])
    with pytest.raises(Exception) as info:  # noqa: PT011
        run_files.load_run(f)
    check_error(info.value, damaged[case])


@pytest.mark.parametrize("case", sorted(DAMAGES))
def test_report_raises_one_line_error(
    damaged: dict[str, Path], good_bag: Path, bag_root: Path, case: str
) -> None:
    """report([good, damaged]): the damaged run's error, before anything is drawn."""
    bag = damaged[case]
    out = bag_root / "reports" / case
    with pytest.raises(Exception) as info:  # noqa: PT011
        report.report([good_bag, bag], out)
    check_error(info.value, bag)


def _problems(res: subprocess.CompletedProcess[str], bag: Path, code: int | None) -> list[str]:
    problems = []
    if "Traceback" in res.stderr:
        problems.append("traceback: " + res.stderr.strip().splitlines()[-1])
    if code is not None and res.returncode != code:
        problems.append(f"exit {res.returncode} (expected {code})")
    if code is None and res.returncode in (0, None):
        problems.append(f"exit {res.returncode} (expected non-zero)")
    lines = message_lines(res.stderr)
    if len(lines) != 1 or "error" not in lines[0]:
        problems.append(f"not one error line: {lines[-3:]!r}")
    elif str(bag) not in lines[0]:
        problems.append(f"bag not named: {lines[0]!r}")
    return problems


CLI_REPORT_CASES = [
    "garbage-mcap",
    "truncated-half",
    "no-metadata",
    "empty-dir",
    "garbage-metadata",
    "record-length",
    "cdr-header",
]


def test_cli_report_exits_2_with_one_line(damaged: dict[str, Path], bag_root: Path) -> None:
    """``ums-control report DAMAGED`` → exit 2, one ``error: ...`` line naming the bag."""
    cmds = {
        case: [
            sys.executable,
            "-m",
            "ums_control.cli",
            "report",
            str(damaged[case]),
            "--out",
            str(bag_root / "cli-report" / case),
        ]
        for case in CLI_REPORT_CASES
    }
    results = run_many(cmds, bag_root / "procs-report")
    failures = []
    for case, res in results.items():
        problems = _problems(res, damaged[case], 2)
        if not problems and not message_lines(res.stderr)[0].startswith("error: "):
            problems.append("the line does not start with 'error: '")
        if problems:
            failures.append(f"{case}: {'; '.join(problems)}")
    assert not failures, "\n".join(failures)


REPLAY_CASES = ["garbage-mcap", "truncated-half", "no-metadata", "empty-dir", "record-length"]


def test_cli_replay_of_a_damaged_bag_fails_cleanly(
    damaged: dict[str, Path], bag_root: Path
) -> None:
    """``ums-control replay DAMAGED`` → non-zero exit, one error line, no traceback."""
    pytest.importorskip("rclpy")  # a skip that test/conftest.py turns into a failure
    cmds = {
        case: [
            sys.executable,
            "-m",
            "ums_control.cli",
            "replay",
            str(damaged[case]),
            "--delay",
            "0",
        ]
        for case in REPLAY_CASES
    }
    results = run_many(cmds, bag_root / "procs-replay")
    failures = []
    for case, res in results.items():
        problems = _problems(res, damaged[case], None)
        if problems:
            failures.append(f"{case}: {'; '.join(problems)}")
    assert not failures, "\n".join(failures)


# --------------------------------------------------------------------------- salvage


def _same_values(run: SimResult, good: SimResult) -> list[str]:
    """Signals of ``run`` that differ from ``good`` on the samples ``run`` has.

    ``run`` may be shorter (a salvaged prefix) and NaN where a sample is missing; every
    value it does hold must equal ``good``'s exactly (no tolerance).
    """
    bad = sorted(set(good.signals) ^ set(run.signals))
    n = len(run.signals["t"])
    if n > len(good.signals["t"]):
        return [f"{n} samples, the undamaged bag has {len(good.signals['t'])}"]
    for name in sorted(set(good.signals) & set(run.signals)):
        have = np.asarray(run.signals[name], dtype=float)
        want = np.asarray(good.signals[name], dtype=float)[:n]
        present = ~np.isnan(have)
        if have.shape != want.shape or not np.array_equal(have[present], want[present]):
            bad.append(name)
    return bad


def _verdict(bag: Path, good: SimResult) -> str:
    """``error``, ``incomplete`` or ``equal``; fails the test on anything else."""
    try:
        run = run_files.load_run(bag)
    except Exception as exc:  # noqa: BLE001 - the type is checked
        check_error(exc, bag)
        return "error"
    wrong = _same_values(run, good)
    reasons = run_files.incomplete(run)
    assert not wrong, f"{bag}: loaded with wrong values in {wrong}; incomplete: {reasons}"
    if reasons:
        return "incomplete"
    n, want = len(run.signals["t"]), len(good.signals["t"])
    assert n == want, f"{bag}: {n} of {want} samples, not flagged incomplete"
    assert np.array_equal(np.isnan(run.signals["u"]), np.isnan(good.signals["u"])), (
        f"{bag}: samples missing, not flagged incomplete"
    )
    return "equal"


@pytest.fixture(scope="module")
def chunked_bag(bag_root: Path) -> Path:
    """The valid bag with a chunk flushed every 10 samples (as the recorder flushes)."""
    return write_fjm_bag(bag_root / "chunked", flush_every=10)


@pytest.fixture(scope="module")
def chunked_run(chunked_bag: Path) -> SimResult:
    run = run_files.load_run(chunked_bag)
    assert run_files.incomplete(run) == [] and run.meta["crcs"] == [
        "data section",
        "chunks",
        "summary",
    ]
    return run


@pytest.mark.parametrize("fraction", [0.2, 0.5, 0.8])
def test_salvaged_bag_is_flagged_incomplete_with_exact_values(
    chunked_bag: Path, chunked_run: SimResult, bag_root: Path, fraction: float
) -> None:
    """A torn file salvaged by recover_mcap: a prefix, exact, and flagged incomplete.

    Torn at ``fraction`` of the way from the end of the first chunk to the start of the
    last one, so that at least one chunk survives and one is lost whatever the size of
    the run's parameters at the head of the file (20 % of the whole file once fell
    inside the first chunk when the parameter table grew by 95 bytes)."""
    from mcap.reader import make_reader

    torn = bag_root / f"torn-{fraction}"
    shutil.copytree(chunked_bag, torn)
    data = _mcap(torn).read_bytes()
    with _mcap(torn).open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    first_end = chunks[0].chunk_start_offset + chunks[0].chunk_length
    last_start = chunks[-1].chunk_start_offset
    _mcap(torn).write_bytes(data[: first_end + int((last_start - first_end) * fraction)])
    salvaged = bag_root / f"salvaged-{fraction}"
    assert recover_mcap(torn, salvaged) > 0
    run = run_files.load_run(salvaged)
    reasons = run_files.incomplete(run)
    assert any("salvaged by recover_mcap" in r for r in reasons), reasons
    n = len(run.signals["t"])
    assert 0 < n < len(chunked_run.signals["t"])
    assert any(f"{n} of 51 planned samples" in r for r in reasons), reasons
    assert _same_values(run, chunked_run) == []


def test_incomplete_reaches_every_report_and_reobserve(chunked_bag: Path, bag_root: Path) -> None:
    """metrics.json, table.md, report.md, the CLI's stderr and reobserve carry it."""
    torn = bag_root / "torn-report"
    shutil.copytree(chunked_bag, torn)
    data = _mcap(torn).read_bytes()
    _mcap(torn).write_bytes(data[: len(data) // 2])
    salvaged = bag_root / "salvaged-report"
    recover_mcap(torn, salvaged)
    out = bag_root / "report-incomplete"
    res = report.report([chunked_bag, salvaged], out, labels=["whole", "salvaged"])
    assert list(res.incomplete) == ["salvaged"]
    metrics = json.loads(res.metrics_json.read_text(encoding="utf-8"))
    assert "incomplete" not in metrics["whole"]
    assert metrics["salvaged"]["incomplete"] == res.incomplete["salvaged"]
    for path in (res.table_md, res.report_md):
        text = path.read_text(encoding="utf-8")
        assert "Incomplete: salvaged" in text or "**incomplete**" in text, path
        assert "salvaged by recover_mcap" in text, path
        assert "planned samples recorded" in text, path
    from ums_control.analysis.reobserve import reobserve

    reob = reobserve(salvaged, "fjm_smo_hsmc")
    assert reob.incomplete[: len(res.incomplete["salvaged"])] == res.incomplete["salvaged"]
    assert reob.as_json()["incomplete"] == reob.incomplete
    cmds = {
        "report": [
            sys.executable,
            "-m",
            "ums_control.cli",
            "report",
            str(salvaged),
            "--out",
            str(bag_root / "cli-incomplete"),
        ],
        "reobserve": [
            sys.executable,
            "-m",
            "ums_control.cli",
            "reobserve",
            str(salvaged),
            "--scenario",
            "fjm_smo_hsmc",
        ],
    }
    results = run_many(cmds, bag_root / "procs-incomplete")
    for name, proc in results.items():
        assert proc.returncode == 0, f"{name}: {proc.stderr}"
        lines = [ln for ln in message_lines(proc.stderr) if ln.startswith("incomplete: ")]
        assert lines, f"{name}: no incomplete line in {proc.stderr!r}"
        assert any("salvaged by recover_mcap" in ln for ln in lines), lines


# --------------------------------------------------------------------------- hypothesis

damage_st = st.tuples(
    st.sampled_from(["xor", "zero", "random", "insert", "cut", "ones"]),
    st.floats(0.0, 1.0),  # where (fraction of the file)
    st.integers(1, 400),  # how many bytes
    st.integers(0, 2**32 - 1),  # seed of the bytes
)
_FUZZ = itertools.count()


def damage_bytes(src: bytes, damages: list[tuple[str, float, int, int]]) -> bytes:
    """``src`` (an MCAP file) with each damage applied between the two magics."""
    out = bytearray(src)
    for mode, where, n, seed in damages:
        rng = random.Random(seed)
        size = len(out)
        off = len(MAGIC) + int(where * max(0, size - 2 * len(MAGIC) - 1))
        end = max(off, min(off + n, size - len(MAGIC)))
        if mode == "xor":
            for i in range(off, end):
                out[i] ^= rng.randrange(1, 256)
        elif mode == "zero":
            out[off:end] = bytes(end - off)
        elif mode == "ones":
            out[off:end] = b"\xff" * (end - off)
        elif mode == "random":
            out[off:end] = rng.randbytes(end - off)
        elif mode == "insert":
            out[off:off] = rng.randbytes(n)
        else:
            del out[off:]
    return bytes(out)


@settings(
    max_examples=100,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(damages=st.lists(damage_st, min_size=1, max_size=3))
def test_randomly_damaged_bag(
    chunked_bag: Path, chunked_run: SimResult, bag_root: Path, damages
) -> None:
    """Random damage: an error, a run flagged incomplete with exact values, or exact.

    The same for what recover_mcap salvages from the damaged file (when it can).
    """
    bag = bag_root / f"fuzz{next(_FUZZ)}"
    shutil.copytree(chunked_bag, bag)
    _mcap(bag).write_bytes(damage_bytes(_mcap(chunked_bag).read_bytes(), damages))
    salvaged = bag.with_name(bag.name + "-salvaged")
    try:
        _verdict(bag, chunked_run)
        try:
            recovered = recover_mcap(bag, salvaged)
        except BagError as exc:
            check_error(exc, bag)
        else:
            if recovered:
                assert _verdict(salvaged, chunked_run) in ("error", "incomplete")
    finally:
        shutil.rmtree(bag, ignore_errors=True)
        shutil.rmtree(salvaged, ignore_errors=True)


# --------------------------------------------------------------------------- CRCs
#
# Offsets in MCAP records (opcode u8, length u64, then the body): Chunk body =
# message_start_time u64, message_end_time u64, uncompressed_size u64,
# uncompressed_crc u32, ...; DataEnd body = data_section_crc u32; Statistics body =
# message_count u64, schema_count u16, channel_count u32, attachment_count u32,
# metadata_count u32, chunk_count u32, message_start_time u64, message_end_time u64.
# The footer's summary_crc is the file's last u32 before the closing magic.

_CHUNK_CRC_AT = 9 + 24
_STATS_END_TIME_AT = 9 + 8 + 2 + 4 + 4 + 4 + 4 + 8


def _data_end(b: bytes | bytearray) -> int:
    (off,) = [o for o, op, _ in _records(b, len(MAGIC), len(b)) if op == 0x0F]
    return off


def _fix_data_section_crc(b: bytearray) -> None:
    """Store the data-section CRC of ``b`` as it now is (covers the bytes before DataEnd)."""
    off = _data_end(b)
    struct.pack_into("<I", b, off + 9, zlib.crc32(bytes(b[:off])))


def _in_a_chunk(b: bytearray, zero_crc: bool) -> None:
    """The last double of a message in the third chunk off by one in its last bit."""
    chunks = [o for o, op, _ in _records(b, len(MAGIC), len(b)) if op == 0x06]
    chunk = chunks[2]
    end = chunks[3]
    (msg_off,) = [o for o in _message_records(b) if chunk < o < end][-1:]
    ln = struct.unpack_from("<Q", b, msg_off + 1)[0]
    b[msg_off + 9 + ln - 8] ^= 0x01
    if zero_crc:
        struct.pack_into("<I", b, chunk + _CHUNK_CRC_AT, 0)
    _fix_data_section_crc(b)  # only the chunk's own CRC sees the change


def _in_the_data_section(b: bytearray, zero_crc: bool) -> None:
    """One letter of the Header record's ``library`` (top level, outside every chunk).

    (The ``ums_control`` metadata record is no candidate: its parameters carry their
    own SHA-256, a second check.)
    """
    off = len(MAGIC)
    assert b[off] == 0x01, "no Header record after the magic"
    profile_len = struct.unpack_from("<I", b, off + 9)[0]
    library = off + 9 + 4 + profile_len + 4
    assert bytes(b[library : library + 11]) == b"ums_control"
    b[library] = ord("U")
    if zero_crc:
        struct.pack_into("<I", b, _data_end(b) + 9, 0)


def _in_the_summary(b: bytearray, zero_crc: bool) -> None:
    """The Statistics record's message_end_time, one bit off."""
    de = _data_end(b)
    summary = de + 9 + 4
    (stats,) = [o for o, op, _ in _records(b, summary, len(b) - len(MAGIC)) if op == 0x0B]
    b[stats + _STATS_END_TIME_AT] ^= 0x01
    if zero_crc:
        struct.pack_into("<I", b, len(b) - len(MAGIC) - 4, 0)


CRC_DAMAGES: dict[str, Callable[[bytearray, bool], None]] = {
    "chunk": _in_a_chunk,
    "data section": _in_the_data_section,
    "summary": _in_the_summary,
}


def _crc_damaged(src: Path, dst: Path, region: str, zero_crc: bool) -> Path:
    shutil.copytree(src, dst)
    b = bytearray(_mcap(src).read_bytes())
    CRC_DAMAGES[region](b, zero_crc)
    _mcap(dst).write_bytes(bytes(b))
    return dst


@pytest.mark.parametrize("region", sorted(CRC_DAMAGES))
def test_each_crc_catches_damage_only_it_can_see(
    chunked_bag: Path, chunked_run: SimResult, bag_root: Path, region: str
) -> None:
    """Damage that parses, in the region one CRC covers: that CRC's one-line error."""
    tag = region.replace(" ", "-")
    bag = _crc_damaged(chunked_bag, bag_root / f"crc-{tag}", region, zero_crc=False)
    with pytest.raises(Exception) as info:  # noqa: PT011 - the type is checked below
        run_files.load_run(bag)
    check_error(info.value, bag)
    assert f"CRC mismatch in the {region} (the file is damaged)" in str(info.value)
    # The same damage with that CRC not stored loads: nothing else would have caught it.
    unchecked = _crc_damaged(chunked_bag, bag_root / f"nocrc-{tag}", region, zero_crc=True)
    run = run_files.load_run(unchecked)
    if region == "chunk":  # a recorded value silently changed (the other chunks' CRCs stay)
        assert _same_values(run, chunked_run), "the damaged double was not a recorded value"
    else:
        assert region not in run.meta["crcs"], run.meta["crcs"]
