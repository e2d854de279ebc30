"""Fast decoding of the nodes' four message types from a bag's CDR bytes (XCDR1).

:func:`_decode` gives a bag message as a light object with the message's field names
(the :mod:`ums_control.interface` decoders are duck-typed), falling back to rosbags'
deserializer for anything the small reader does not understand. Used by
:mod:`.signals` and :mod:`.measurements`.

Imports: ``interface``; never ``rclpy``.
"""

from __future__ import annotations

import struct
from pathlib import Path
from typing import Any

from .. import interface as itf
from .errors import BagError, BagSignalsError

# --------------------------------------------------------------------------- fast CDR

# The nodes' messages are decoded with a small CDR (XCDR1) reader into light objects
# with the message's field names (the interface decoders are duck-typed). Any message
# it does not understand (bad encapsulation, out-of-bounds lengths, a string without
# its NUL) is decoded by rosbags instead; the bytes themselves are CRC-checked by
# check.check_bag before. Measured on this 2-core machine under load (30 000-sample
# FJM bag of test_bad_bags.write_fjm_bag, min of 3): ~25 us per message, 0.7-1.6x
# rosbags' deserializer, and signals_from_bag 8.2 s against 8.7 s with rosbags alone;
# an earlier "ten times faster" did not reproduce.


class _Obj:
    __slots__ = ("__dict__",)

    def __init__(self, **kw: Any) -> None:
        self.__dict__.update(kw)


class _Cdr:
    __slots__ = ("buf", "pos", "e")

    def __init__(self, buf: bytes) -> None:
        if len(buf) < 4 or buf[0] != 0 or buf[1] not in (0, 1):
            raise ValueError("unsupported CDR encapsulation")
        self.buf = buf
        self.pos = 4
        self.e = "<" if buf[1] else ">"

    def _align(self, n: int) -> None:
        r = (self.pos - 4) % n
        if r:
            self.pos += n - r

    def u32(self) -> int:
        self._align(4)
        (v,) = struct.unpack_from(self.e + "I", self.buf, self.pos)
        self.pos += 4
        return int(v)

    def i32(self) -> int:
        self._align(4)
        (v,) = struct.unpack_from(self.e + "i", self.buf, self.pos)
        self.pos += 4
        return int(v)

    def string(self) -> str:
        n = self.u32()
        raw = self.buf[self.pos : self.pos + n]
        if len(raw) != n:
            raise ValueError("truncated string")
        if n and raw[-1] != 0:
            raise ValueError("string without its NUL terminator")
        self.pos += n
        return raw[:-1].decode() if n else ""

    def f64s(self, n: int) -> tuple[float, ...]:
        if n == 0:
            return ()
        self._align(8)
        out = struct.unpack_from(f"{self.e}{n}d", self.buf, self.pos)
        self.pos += 8 * n
        return out

    def f64_seq(self) -> tuple[float, ...]:
        return self.f64s(self.u32())

    def header(self) -> _Obj:
        sec = self.i32()
        nsec = self.u32()
        return _Obj(stamp=_Obj(sec=sec, nanosec=nsec), frame_id=self.string())


def _v3(c: _Cdr) -> _Obj:
    x, y, z = c.f64s(3)
    return _Obj(x=x, y=y, z=z)


def _fast_joint_state(buf: bytes) -> Any:
    c = _Cdr(buf)
    header = c.header()
    names = [c.string() for _ in range(c.u32())]
    return _Obj(
        header=header, name=names, position=c.f64_seq(), velocity=c.f64_seq(), effort=c.f64_seq()
    )


def _fast_multi_array(buf: bytes) -> Any:
    c = _Cdr(buf)
    dims = []
    for _ in range(c.u32()):
        label = c.string()
        size = c.u32()
        stride = c.u32()
        dims.append(_Obj(label=label, size=size, stride=stride))
    offset = c.u32()
    return _Obj(layout=_Obj(dim=dims, data_offset=offset), data=c.f64_seq())


def _fast_odometry(buf: bytes) -> Any:
    c = _Cdr(buf)
    header = c.header()
    child = c.string()
    px, py, pz, qx, qy, qz, qw = c.f64s(7)
    c.f64s(36)
    lin = _v3(c)
    ang = _v3(c)
    pose = _Obj(position=_Obj(x=px, y=py, z=pz), orientation=_Obj(x=qx, y=qy, z=qz, w=qw))
    return _Obj(
        header=header,
        child_frame_id=child,
        pose=_Obj(pose=pose),
        twist=_Obj(twist=_Obj(linear=lin, angular=ang)),
    )


def _fast_wrench(buf: bytes) -> Any:
    c = _Cdr(buf)
    header = c.header()
    force = _v3(c)
    torque = _v3(c)
    return _Obj(header=header, wrench=_Obj(force=force, torque=torque))


_FAST = {
    itf.MSG_JOINT_STATE: _fast_joint_state,
    itf.MSG_FLOAT64_MULTI_ARRAY: _fast_multi_array,
    itf.MSG_ODOMETRY: _fast_odometry,
    itf.MSG_WRENCH_STAMPED: _fast_wrench,
}


def _decode(m: Any, bag: Path) -> Any:
    """A bag message as an object with the message's fields (fast path, else rosbags)."""
    fast = _FAST.get(m.msgtype)
    if fast is not None:
        try:
            return fast(m.rawdata)
        except (ValueError, struct.error, UnicodeDecodeError):
            pass
    try:
        return m.decode()
    except BagError as exc:
        raise BagSignalsError(f"{bag}: {exc}") from None
