"""The class-(1) sliding polynomial against the linearised loop written out as a matrix.

On S = 0 with true states (docs/design.md §5): ė1 = −a e1 − r(ė3 + b e3) and, f2
linearised about the reference, ë3 = κ e1 + p ė1 − w e3 + q ė3. The state (e1, e3, ė3)
then moves by a 3×3 matrix written out here from those two equations; its eigenvalues
must be the roots of :func:`jacobian_polynomial` — and, for p = q = 0, those of the FJM's
closed form :func:`sliding_polynomial` with κ = K/I, w = K/I + G.
"""

from __future__ import annotations

import numpy as np
import pytest

from ums_control.core.gain_sliding import jacobian_polynomial, max_real_root, sliding_polynomial


def _loop_matrix(a: float, b: float, r: float, kappa: float, w: float, p: float, q: float):
    """d/dt (e1, e3, ė3) on S = 0, from the two equations of the module doc."""
    de1 = np.array([-a, -r * b, -r])  # ė1 in terms of (e1, e3, ė3)
    dd3 = np.array([kappa, -w, q]) + p * de1  # ë3 = κ e1 − w e3 + q ė3 + p ė1
    return np.array([de1, [0.0, 0.0, 1.0], dd3])


CASES = [
    (2.115, 0.75, 0.5278, 5.0, 12.0, 0.0, 0.0),  # the FJM's numbers
    (3.0, 1.0, -1.0, -7.0, -1e-4, 0.0, 0.0),  # a ball and beam, β < 0
    (3.0, 1.0, -1.0, -7.0, -0.02, 0.3, 0.0),  # with ∂f2/∂x2
    (1.5, 0.4, 2.0, 1.2, 3.0, -0.2, 0.7),  # every term
]


@pytest.mark.parametrize("case", CASES)
def test_the_polynomial_is_the_loops_characteristic_polynomial(case: tuple[float, ...]) -> None:
    a, b, r, kappa, w, p, q = case
    eig = np.sort_complex(np.linalg.eigvals(_loop_matrix(*case)))
    roots = np.sort_complex(np.roots(jacobian_polynomial(a, b, kappa, r, w, p, q)))
    assert roots == pytest.approx(eig, abs=1e-9)
    assert float(max_real_root(jacobian_polynomial(a, b, kappa, r, w, p, q))) == pytest.approx(
        float(eig.real.max()), abs=1e-9
    )


def test_the_fjm_closed_form_is_the_case_kappa_k_over_i() -> None:
    a, b, r, k_over_i = 2.115, 0.75, 0.5278, 5.0
    G = np.linspace(2.6, 9.8, 7)
    fjm = sliding_polynomial(a, b, k_over_i, r, G)
    mine = jacobian_polynomial(a, b, k_over_i, r, k_over_i + G)
    for x, y in zip(fjm, mine):
        assert np.broadcast_to(y, G.shape) == pytest.approx(np.broadcast_to(x, G.shape))


def test_the_sign_of_beta_decides_for_a_negative_coupling() -> None:
    """κ < 0 (ball and beam): r = β/α > 0 leaves κ r (a − b) < 0, a root in the right half."""
    a, b, kappa, w = 3.0, 1.0, -7.0, 0.0
    assert float(max_real_root(jacobian_polynomial(a, b, kappa, 1.0, w))) > 0.0
    assert float(max_real_root(jacobian_polynomial(a, b, kappa, -1.0, w))) < 0.0
