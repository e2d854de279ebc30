"""The class-(1) metrics of a regulation, x3d ≡ 0 (docs/design.md §9).

Settling band 2 % of |x3(0)|; overshoot the largest excursion past 0 on the side away
from x3(0), in % of |x3(0)|. A made-up trajectory whose numbers are known by
construction: x3 = ±0.5 at t = 0, out to ±0.6 at t = 0.5 s (so max|x3| is not |x3(0)|), back
to ±0.5 at t = 1 s, a ramp to ∓0.1 at t = 2 s, a ramp back to ±0.005 at
t = 3 s, then held (band 0.01: settled where the second ramp crosses ∓0.01, t = 2 + 0.09/0.105 s;
overshoot 100·0.1/0.5 = 20 %).
"""

from __future__ import annotations

import numpy as np
import pytest

from ums_control.systems import ConfigError
from ums_control.systems.class1 import CLASS1

T = np.round(np.arange(0, 30001) * 1e-3, 12)


def signals(sign: float, x3d: np.ndarray | None = None) -> dict[str, np.ndarray]:
    x3 = sign * np.interp(T, [0, 0.5, 1, 2, 3, 30], [0.5, 0.6, 0.5, -0.1, 0.005, 0.005])
    zero = np.zeros_like(T)
    out = {"t": T, "x3": x3, "x3d": zero if x3d is None else x3d, "u": np.sin(T), "S": zero}
    for name in ("x1", "x2", "x4", "x1d"):
        out[name] = zero
    for i in range(1, 5):
        out[f"x{i}_hat"] = out[f"x{i}"]
    return out


@pytest.mark.parametrize("sign", [1.0, -1.0], ids=["x3(0) > 0", "x3(0) < 0"])
def test_regulation_band_and_overshoot_are_relative_to_x3_0(sign: float) -> None:
    m = CLASS1.metrics(signals(sign), {"controller": {"phi": 0.1}})
    assert m["settling_time"] == pytest.approx(2.0 + 0.09 / 0.105, abs=1.5e-3)
    assert m["overshoot_pct"] == pytest.approx(20.0, rel=1e-9)
    assert np.isfinite(m["e3_rms"]) and m["e3_rms"] == pytest.approx(0.005)  # |e3| on [5, 30]


def test_nothing_to_regulate_is_refused() -> None:
    s = signals(1.0)
    s["x3"] = np.zeros_like(T)
    with pytest.raises(ConfigError, match=r"x3d = 0 and x3\(0\) = 0"):
        CLASS1.metrics(s, {"controller": {"phi": 0.1}})


def test_tracking_keeps_the_band_of_max_abs_x3d() -> None:
    """x3d ≠ 0: 2 % of max|x3d| (here 0.5 sin t, band 0.01), not of |x3(0)|."""
    x3d = 0.5 * np.sin(T)
    s = signals(1.0, x3d)
    s["x3"] = x3d + np.where(T < 4.0, 0.05, 0.008)  # inside 0.01 from t = 4 s on
    m = CLASS1.metrics(s, {"controller": {"phi": 0.1}})
    assert m["settling_time"] == pytest.approx(4.0)
    assert m["overshoot_pct"] == pytest.approx(100.0 * 0.05 / 0.5)
