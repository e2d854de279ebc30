"""The ``controller/status`` row: its fields, layout, fill and decode (docs/design.md §7).

A ``Float64MultiArray`` whose ``layout.dim[0].label`` is the comma-joined field names
(:data:`FJM_STATUS_FIELDS`, :data:`USV_STATUS_FIELDS`) and whose data is one row.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, Final

from .checks import MessageRejected, float_array

FJM_STATUS_FIELDS: Final = (
    "t", "S", "s1", "s2", "e1", "e2", "e3", "e4",
    "x1d", "x2d", "x3d", "x4d", "u_raw", "u",
)  # fmt: skip
"""Fields of the FJM ``controller/status`` row (docs/design.md §1.3 symbols)."""
USV_STATUS_FIELDS: Final = (
    "t", "S1", "S2", "z1e", "z2e", "z3e", "z1", "z2", "z3",
    "tau_u_raw", "tau_r_raw", "tau_u", "tau_r",
)  # fmt: skip
"""Fields of the USV ``controller/status`` row (docs/design.md §2 symbols)."""


def status_label(fields: Sequence[str]) -> str:
    """``layout.dim[0].label`` of a status message: the comma-joined field names."""
    return ",".join(fields)


def fjm_status_values(t: float, out: Any) -> tuple[float, ...]:
    """A status row (in :data:`FJM_STATUS_FIELDS` order) from a core FJMControlOutput."""
    e1, e2, e3, e4 = out.e
    r1, r2, r3, r4 = out.ref
    return (t, out.S, out.s1, out.s2, e1, e2, e3, e4, r1, r2, r3, r4, out.u_raw, out.u)


def usv_status_values(t: float, out: Any) -> tuple[float, ...]:
    """A status row (in :data:`USV_STATUS_FIELDS` order) from a core USVControlOutput."""
    z1e, z2e, z3e = out.ze
    z1, z2, z3 = out.z
    tu_raw, tr_raw = out.tau_raw
    return (t, out.S1, out.S2, z1e, z2e, z3e, z1, z2, z3, tu_raw, tr_raw, out.tau_u, out.tau_r)


def fill_status_layout(
    msg: Any, fields: Sequence[str], dim_factory: Callable[[], Any] | None = None
) -> None:
    """Write the status layout (label = comma-joined ``fields``) into a Float64MultiArray.

    Parameters
    ----------
    msg : Float64MultiArray-like
    fields : sequence of str
    dim_factory : callable, optional
        Makes a ``std_msgs/MultiArrayDimension`` (the rclpy or rosbags class);
        needed when ``msg.layout.dim`` is empty.
    """
    dims = list(msg.layout.dim)
    if not dims:
        if dim_factory is None:
            raise ValueError("msg.layout.dim is empty: pass dim_factory")
        dims = [dim_factory()]
    d = dims[0]
    d.label = status_label(fields)
    d.size = len(fields)
    d.stride = len(fields)
    msg.layout.dim = dims[:1]
    msg.layout.data_offset = 0


def fill_status(
    msg: Any,
    fields: Sequence[str],
    values: Sequence[float],
    dim_factory: Callable[[], Any] | None = None,
) -> None:
    """A ``controller/status`` message: layout (when not already set) and one row."""
    if len(values) != len(fields):
        raise ValueError(f"{len(values)} status values for {len(fields)} fields")
    label = status_label(fields)
    if not msg.layout.dim or msg.layout.dim[0].label != label:
        fill_status_layout(msg, fields, dim_factory)
    msg.data = float_array(msg.data, [float(v) for v in values])


def decode_status(msg: Any, fields: Sequence[str] | None = None) -> dict[str, float]:
    """``controller/status`` → {field: value}.

    Parameters
    ----------
    fields : sequence of str, optional
        When given, the message's label must list exactly these fields.

    Raises
    ------
    MessageRejected
        No layout, label/data length mismatch, or unexpected fields. Values are
        not required to be finite (the status reports what the controller computed).
    """
    if not len(msg.layout.dim):
        raise MessageRejected("status message has no layout (expected dim[0].label)")
    names = tuple(str(msg.layout.dim[0].label).split(","))
    if fields is not None and names != tuple(fields):
        raise MessageRejected(f"status fields {list(names)} != expected {list(fields)}")
    data = msg.data
    if len(data) != len(names):
        raise MessageRejected(f"status has {len(data)} values for {len(names)} fields")
    return {n: float(v) for n, v in zip(names, data)}
