"""Potential functions σ(e; c, λ) and slopes ζ = dσ/de (docs/design.md §1.3; Eqs. 30-31, 44-47)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from ums_control.core.potentials import SIGMA_KINDS, sigma, sigma_slope

KINDS = ("linear", "saturation", "tanh")
err = st.floats(-20.0, 20.0, allow_nan=False, allow_infinity=False)
gain = st.floats(0.05, 20.0, allow_nan=False, allow_infinity=False)
kinds = st.sampled_from(KINDS)


def test_kinds_listed() -> None:
    assert set(SIGMA_KINDS) == set(KINDS)


@pytest.mark.parametrize(
    ("kind", "e", "c", "lam", "want_sigma", "want_zeta"),
    [
        ("linear", 0.3, 2.0, 0.7, 0.6, 2.0),
        ("linear", -1.5, 4.5, 0.47, -6.75, 4.5),
        ("saturation", 0.05, 4.5, 0.47, 0.225, 4.5),  # |c e| = 0.225 < λ
        ("saturation", 0.2, 4.5, 0.47, 0.47, 0.0),  # |c e| = 0.9 > λ
        ("saturation", -0.2, 4.5, 0.47, -0.47, 0.0),
        ("saturation", -0.01, 5.0, 0.15, -0.05, 5.0),
        ("tanh", 0.0, 4.5, 0.47, 0.0, 4.5 * 0.47),
        ("tanh", 1.0, 2.0, 0.5, 2.0 * math.tanh(0.5), 2.0 * 0.5 / math.cosh(0.5) ** 2),
        ("tanh", -3.0, 5.0, 0.15, -5.0 * math.tanh(0.45), 5.0 * 0.15 / math.cosh(0.45) ** 2),
    ],
)
def test_values(kind, e, c, lam, want_sigma, want_zeta) -> None:
    assert sigma(e, c, lam, kind) == pytest.approx(want_sigma, rel=1e-14, abs=1e-15)
    assert sigma_slope(e, c, lam, kind) == pytest.approx(want_zeta, rel=1e-14, abs=1e-15)


@pytest.mark.parametrize("kind", KINDS)
def test_zero_at_zero(kind: str) -> None:
    """(P1): σ(0) = 0."""
    assert sigma(0.0, 3.0, 0.4, kind) == 0.0


@settings(max_examples=300, deadline=None)
@given(e=err, c=gain, lam=gain, kind=kinds)
def test_slope_is_numerical_derivative(e, c, lam, kind) -> None:
    """ζ = dσ/de (central difference), away from the kinks |c e| = λ of the saturation."""
    h = 1e-6
    if kind == "saturation":
        assume(abs(abs(c * e) - lam) > 10 * c * h)
    fd = (sigma(e + h, c, lam, kind) - sigma(e - h, c, lam, kind)) / (2 * h)
    z = sigma_slope(e, c, lam, kind)
    assert abs(fd - z) <= 1e-6 * max(1.0, c * lam, c), (fd, z)


@settings(max_examples=300, deadline=None)
@given(e=err, c=gain, lam=gain)
def test_saturation_bounded(e, c, lam) -> None:
    s = sigma(e, c, lam, "saturation")
    assert abs(s) <= lam
    assert s == (c * e if abs(c * e) <= lam else math.copysign(lam, e))


@settings(max_examples=300, deadline=None)
@given(e=err, c=gain, lam=gain)
def test_tanh_bounded(e, c, lam) -> None:
    assert abs(sigma(e, c, lam, "tanh")) <= c
    assert 0.0 <= sigma_slope(e, c, lam, "tanh") <= c * lam


@settings(max_examples=300, deadline=None)
@given(e=err, c=gain, lam=gain, kind=kinds)
def test_odd_symmetry(e, c, lam, kind) -> None:
    """σ(−e) = −σ(e) and ζ(−e) = ζ(e)."""
    assert sigma(-e, c, lam, kind) == -sigma(e, c, lam, kind)
    assert sigma_slope(-e, c, lam, kind) == sigma_slope(e, c, lam, kind)


@settings(max_examples=300, deadline=None)
@given(e=err, c=gain, lam=gain, kind=kinds)
def test_sector_property(e, c, lam, kind) -> None:
    """(P1)/(P3): e·σ(e) ≥ 0, strictly for e ≠ 0; b1·σ² ≤ e·σ with b1 = 1/max ζ."""
    s = sigma(e, c, lam, kind)
    assert e * s >= 0.0
    if abs(e) > 1e-100:  # (below that e·σ underflows)
        assert e * s > 0.0
        zmax = c * lam if kind == "tanh" else c
        assert s * s / zmax <= e * s * (1 + 1e-12)


@pytest.mark.parametrize("kind", KINDS)
def test_p3_upper_bound_on_a_bounded_domain(kind: str) -> None:
    """(P3): e·σ ≤ b2·σ² holds on |e| ≤ E with b2 = E / |σ(E)| (σ monotone)."""
    c, lam, E = 4.5, 0.47, 2.0
    e = np.linspace(-E, E, 4001)
    e = e[e != 0.0]
    s = sigma(e, c, lam, kind)
    b2 = E / abs(sigma(E, c, lam, kind))
    assert np.all(e * s <= b2 * s * s * (1 + 1e-12))


@pytest.mark.parametrize("kind", KINDS)
def test_potential_positive_definite(kind: str) -> None:
    """(P1): Σ(e) = ∫₀ᵉ σ > 0 for e ≠ 0 (trapezoid), σ increasing near 0 (P2)."""
    c, lam = 5.0, 0.15
    for end in (-3.0, -0.01, 0.01, 0.5, 3.0):
        grid = np.linspace(0.0, end, 2001)
        vals = sigma(grid, c, lam, kind)
        Sigma = float(np.sum(0.5 * (vals[1:] + vals[:-1]) * np.diff(grid)))
        assert Sigma > 0.0, (end, Sigma)
    near = np.linspace(-0.01, 0.01, 201)
    assert np.all(sigma_slope(near, c, lam, kind) > 0.0)
    assert np.all(np.diff(sigma(near, c, lam, kind)) > 0.0)


@pytest.mark.parametrize("kind", KINDS)
def test_float_and_array_inputs_agree(kind: str) -> None:
    """A batch of errors gives the same values as one float at a time.

    linear and saturation: bit for bit. tanh: the float path uses math.tanh and the
    array path np.tanh, which may differ in the last bits (≤ 4 ulp).
    """
    e = np.concatenate([np.linspace(-3.0, 3.0, 1201), [0.0, -0.0, 1e-12, 0.104444, 0.03]])
    c, lam = 4.5, 0.47
    s_arr, z_arr = sigma(e, c, lam, kind), sigma_slope(e, c, lam, kind)
    assert isinstance(s_arr, np.ndarray) and s_arr.shape == e.shape
    assert isinstance(z_arr, np.ndarray) and z_arr.shape == e.shape
    s_f = np.array([sigma(float(v), c, lam, kind) for v in e])
    z_f = np.array([sigma_slope(float(v), c, lam, kind) for v in e])
    assert all(type(sigma(float(v), c, lam, kind)) is float for v in e[:5])
    if kind == "tanh":
        np.testing.assert_array_max_ulp(s_arr, s_f, maxulp=4)
        np.testing.assert_allclose(z_arr, z_f, rtol=1e-14, atol=1e-15)
    else:
        np.testing.assert_array_equal(s_arr, s_f)
        np.testing.assert_array_equal(z_arr, z_f)


def test_array_gains_broadcast() -> None:
    """Batched gains (B,) with batched errors (B,): elementwise."""
    e = np.array([0.05, 0.2, -0.2])
    c = np.array([4.5, 4.5, 1.0])
    lam = np.array([0.47, 0.47, 0.1])
    np.testing.assert_array_equal(sigma(e, c, lam, "saturation"), [0.225, 0.47, -0.1])
    np.testing.assert_array_equal(sigma_slope(e, c, lam, "saturation"), [4.5, 0.0, 0.0])


@pytest.mark.parametrize("fn", [sigma, sigma_slope])
def test_unknown_kind_raises(fn) -> None:
    with pytest.raises(ValueError):
        fn(0.1, 1.0, 1.0, "cubic")
