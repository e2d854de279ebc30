"""Per lock-step sample: where the wall time and the CPU go, by node and by kind.

:func:`breakdown` turns the process profiles of one profiled run
(:mod:`ums_control.ros.loop_profile`, ``$UMS_LOOP_PROFILE``) into flat figures
``<label>_...`` [µs per sample]; :func:`breakdown_text` prints them as a table
(``ums-control benchmark``; docs/benchmarks.md, "Where a sample's time goes").

Kinds, per node (the plant, observer and controller; averages over the run's samples,
N = the plant's command callbacks):

* ``code``: our code inside the node's subscription callbacks (decoding, the plant's
  RK4, the observer and controller mathematics, filling messages): callback time
  minus the ``publish`` calls it made (wall: every call; CPU: estimated from the
  sampled calls, mean × count, :data:`ums_control.ros.loop_profile.CPU_EVERY`);
* ``publish``: rclpy's serialisation and Fast DDS' write of the messages the
  callbacks published (on the loop's path: the next node can only start once the
  message is written);
* ``clock``: rclpy's own ``/clock`` callback of a sim-time node (one per sample);
* ``off-CPU`` (printed): wall minus CPU of the above, the time the thread was not
  running: waiting for a core (other processes, the other nodes) or blocked in rclpy;
* ``executor``, CPU only: the spinning thread outside the callbacks (the
  EventsExecutor's dispatch, ``take`` and deserialisation, timers, ``/diagnostics``);
* ``dds_threads``, CPU only: the process's other threads (Fast DDS' receive and event
  threads).

The loop's wall time per sample is the plant's span from its first to its last command
callback over N; what the callbacks of all nodes do not account for is ``transport``:
the three hops from one node's ``publish`` returning to the next node's callback
(delivery, ``take``, dispatch, and waiting for a core). It is a lower bound, 0 when the
nodes' callbacks overlap in time (separate processes on two cores: a writer descheduled
in ``publish`` while the reader it woke already runs). In one process (composed) the
same figures apply to its single process. No rclpy import here.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

LOOP_NODES = ("plant", "observer", "controller")
CLOCK_TOPIC = "/clock"


def _node_topic(key: str) -> tuple[str, str]:
    node, _, topic = key.partition(" ")
    return node, topic


def breakdown(
    profiles: Sequence[Mapping[str, Any]],
    label: str,
    extra_cpu_s: Mapping[str, float] | None = None,
) -> dict[str, float | int]:
    """Flat figures of one profiled run (module docstring).

    Parameters
    ----------
    profiles : sequence of mapping
        :func:`ums_control.ros.loop_profile.read_profiles` of the run.
    label : str
        Prefix of every key (``pipeline``, ``composed``).
    extra_cpu_s : mapping, optional
        CPU seconds of other processes of the run over its running part (the recorder,
        measured with psutil), added as ``<label>_cpu_<name>_us``.

    Returns
    -------
    dict
        ``<label>_samples``, ``<label>_wall_us`` (per sample), per node
        ``<label>_<node>_{code,publish,clock}_{wall,cpu}_us``,
        ``<label>_<node>_executor_cpu_us``, per process ``<label>_proc_<nodes>_...``,
        ``<label>_transport_wall_us``, ``<label>_cpu_total_us`` and
        ``<label>_cores_busy`` (that CPU over the wall time: the cores the run's
        processes kept busy on average).

    Raises
    ------
    ValueError
        No profile names a ``plant`` node with callbacks.
    """
    plant = [p for p in profiles if "plant" in p.get("nodes", [])]
    if not plant:
        raise ValueError("no profile of the plant (was UMS_LOOP_PROFILE set for the run?)")
    n = max(
        (
            int(rec[0])
            for key, rec in plant[0]["callbacks"].items()
            for node, topic in [_node_topic(key)]
            if node == "plant" and topic != CLOCK_TOPIC
        ),
        default=0,
    )
    if n <= 0:
        raise ValueError("the plant's profile has no command callbacks")
    span = float(plant[0]["span_wall_ns"])
    per = 1e-3 / n  # ns in total -> µs per sample
    out: dict[str, float | int] = {f"{label}_samples": n, f"{label}_wall_us": span * per}
    in_callbacks_wall = 0.0
    cpu_total = 0.0
    for prof in profiles:
        nodes: dict[str, dict[str, float]] = {}
        cb_cpu = 0.0
        for key, (count, wall, pub_wall, cpu_n, cpu) in prof["callbacks"].items():
            node, topic = _node_topic(key)
            d = nodes.setdefault(node, {})
            kind = "clock" if topic == CLOCK_TOPIC else "code"
            d[f"{kind}_wall"] = d.get(f"{kind}_wall", 0.0) + (wall - pub_wall)
            d["publish_wall"] = d.get("publish_wall", 0.0) + pub_wall
            est = cpu / cpu_n * count if cpu_n else 0.0  # sampled: mean x count
            d[f"{kind}_cpu"] = d.get(f"{kind}_cpu", 0.0) + est
            cb_cpu += est
            in_callbacks_wall += wall
        for key, (_count, _wall, cpu_n, cpu, in_cb) in prof["publishes"].items():
            node, _topic = _node_topic(key)
            if node in nodes and cpu_n:
                pub_cpu = cpu / cpu_n * in_cb
                d = nodes[node]
                d["publish_cpu"] = d.get("publish_cpu", 0.0) + pub_cpu
                d["code_cpu"] = d.get("code_cpu", 0.0) - pub_cpu  # the callbacks' CPU held it
        for node, d in sorted(nodes.items()):
            for k, v in d.items():
                out[f"{label}_{node}_{k}_us"] = v * per
        win = float(prof.get("cpu_window_wall_ns", 0))
        proc_span = float(prof["span_wall_ns"])
        if win <= 0:
            continue
        thread = float(prof["cpu_window_thread_ns"]) / win * proc_span  # rate x span
        process = float(prof["cpu_window_process_ns"]) / win * proc_span
        tag = "+".join(n_ for n_ in LOOP_NODES if n_ in nodes) or "+".join(sorted(nodes))
        out[f"{label}_proc_{tag}_executor_cpu_us"] = max(0.0, thread - cb_cpu) * per
        out[f"{label}_proc_{tag}_dds_threads_cpu_us"] = max(0.0, process - thread) * per
        out[f"{label}_proc_{tag}_cpu_us"] = process * per
        cpu_total += process * per
    for name, seconds in (extra_cpu_s or {}).items():
        out[f"{label}_cpu_{name}_us"] = seconds * 1e6 / n
        cpu_total += seconds * 1e6 / n
    out[f"{label}_transport_wall_us"] = max(0.0, span - in_callbacks_wall) * per
    out[f"{label}_cpu_total_us"] = cpu_total
    out[f"{label}_cores_busy"] = cpu_total / (span * per) if span > 0 else 0.0
    return {k: _round(k, v) for k, v in out.items()}


def _round(key: str, v: Any) -> Any:
    if not isinstance(v, float):
        return v
    return round(v, 2) if key.endswith("_cores_busy") else round(v, 1)


def breakdown_text(figures: Mapping[str, Any], label: str) -> str:
    """The figures of :func:`breakdown` as a small table (µs per sample)."""
    pre = f"{label}_"
    if f"{pre}wall_us" not in figures:
        return f"{label}: no breakdown"
    get = figures.get
    lines = [
        f"{label}: {get(pre + 'samples')} samples, {get(pre + 'wall_us')} µs wall per sample, "
        f"{get(pre + 'cpu_total_us')} µs CPU per sample (all processes measured): "
        f"{get(pre + 'cores_busy')} cores busy on average",
        f"  {'node':16s} {'kind':10s} {'wall µs':>9s} {'CPU µs':>9s} {'off-CPU µs':>10s}",
    ]
    for node in LOOP_NODES:
        for kind in ("code", "publish", "clock"):
            wall, cpu = get(f"{pre}{node}_{kind}_wall_us"), get(f"{pre}{node}_{kind}_cpu_us")
            if wall is not None:
                off = max(0.0, wall - cpu)  # the CPU is estimated from sampled calls
                lines.append(f"  {node:16s} {kind:10s} {wall:9.1f} {cpu:9.1f} {off:10.1f}")
    hops = get(pre + "transport_wall_us")
    lines.append(f"  {'three hops':16s} {'transport':10s} {hops:9.1f}")
    for key in sorted(k for k in figures if k.startswith(pre + "proc_")):
        proc, _, kind = key[len(pre) + 5 :].removesuffix("_us").partition("_")
        kind = {"cpu": "process", "executor_cpu": "executor", "dds_threads_cpu": "DDS thr."}[kind]
        lines.append(f"  {'process ' + proc:16s} {kind:10s} {'':9s} {figures[key]:9.1f}")
    others = [k for k in figures if k.startswith(pre + "cpu_") and k != pre + "cpu_total_us"]
    for key in sorted(others):
        name = key[len(pre) + 4 : -3]
        lines.append(f"  {'process ' + name:16s} {'process':10s} {'':9s} {figures[key]:9.1f}")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m ums_control.bench.breakdown DIR [LABEL]``: the table of a profiled run.

    ``DIR`` is the ``$UMS_LOOP_PROFILE`` directory of a finished lock-step run. Exit 2
    (one line) when it holds no plant profile.
    """
    import sys

    from ..ros.loop_profile import read_profiles

    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] in ("-h", "--help"):
        print("usage: python -m ums_control.bench.breakdown DIR [LABEL]")
        return 0 if args else 2
    label = args[1] if len(args) > 1 else "run"
    try:
        figures = breakdown(read_profiles(args[0]), label)
    except ValueError as exc:
        print(f"{args[0]}: {exc}", file=sys.stderr)
        return 2
    print(breakdown_text(figures, label))
    return 0


__all__ = ["LOOP_NODES", "breakdown", "breakdown_text", "main"]


if __name__ == "__main__":
    raise SystemExit(main())
