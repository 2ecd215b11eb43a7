"""The RODAS4 coefficient table of the compiled integrator: order conditions and L-stability.

The coefficients are typed in (Hairer & Wanner 1996, Table 7.2, transformed formulation); these
tests recover the untransformed method and check it against the order conditions of the book's
Table 7.1, so a mistyped digit cannot hide behind the oracle tests' tolerances."""

from __future__ import annotations

import numpy as np
import pytest

from vexatlab.simulation import rosenbrock as R


def _tables(tab):
    """The (s, s) matrices and vectors of a RosenbrockTableau, exactly as the stage loop reads
    them (strictly lower triangular a and c)."""
    s = len(tab.alpha)
    A = np.zeros((s, s))
    C = np.zeros((s, s))
    for i in range(s):
        A[i, :i] = tab.a[i, :i]
        C[i, :i] = tab.c[i, :i]
    return A, C, np.array(tab.m), np.array(tab.e), np.array(tab.alpha), np.array(tab.d)


def test_rodas4_is_stiffly_accurate_in_the_tableau():
    """Stage 6 sits at the embedded solution (a_6j = m_j for j < 6, a_65 = 1), y1 adds U_6, and
    U_6 is the error estimate."""
    A, C, M, E, alpha, d = _tables(R.RODAS4)
    np.testing.assert_array_equal(A[5, :5], M[:5])
    assert M[5] == 1.0 and A[5, 4] == 1.0
    np.testing.assert_array_equal(E, [0, 0, 0, 0, 0, 1])
    assert R.RODAS4.error_order == 4.0


def _rodas4_tables():
    return _tables(R.RODAS4)


TABLES = {"rodas4": (*_rodas4_tables(), 4)}


def _untransform(A, C, M, gamma):
    """(α, Γ, b) of a method given in the transformed (U_i) formulation (Hairer & Wanner
    1996, IV.7, Eq. 7.25): Γ⁻¹ = I/γ − C, α = A Γ, bᵀ = Mᵀ Γ."""
    G = np.linalg.inv(np.eye(M.size) / gamma - C)
    return A @ G, G, M @ G


def _order_residuals(alpha, G, b, gamma, order):
    """Residuals of the Rosenbrock order conditions (Hairer & Wanner 1996, Table 7.1)."""
    a = alpha.sum(axis=1)
    B = np.tril(alpha + G, -1)
    bp = B.sum(axis=1)
    res = [b.sum() - 1.0, b @ bp - (0.5 - gamma)]
    if order >= 3:
        res += [b @ a**2 - 1 / 3, b @ (B @ bp) - (1 / 6 - gamma + gamma**2)]
    if order >= 4:
        res += [
            b @ a**3 - 1 / 4,
            b @ (a * (alpha @ bp)) - (1 / 8 - gamma / 3),
            b @ (B @ a**2) - (1 / 12 - gamma / 3),
            b @ (B @ (B @ bp)) - (1 / 24 - gamma / 2 + 1.5 * gamma**2 - gamma**3),
        ]
    return np.array(res)


@pytest.mark.parametrize("name", list(TABLES))
def test_tables_satisfy_the_order_conditions(name):
    A, C, M, E, alpha_i, gamma_i, order = TABLES[name]
    gamma = gamma_i[0]
    alpha, G, b = _untransform(A, C, M, gamma)
    assert np.max(np.abs(_order_residuals(alpha, G, b, gamma, order))) < 1e-13
    # the embedded solution y1 − Σ E_j K_j is one order lower
    _, _, b_hat = _untransform(A, C, M - E, gamma)
    assert np.max(np.abs(_order_residuals(alpha, G, b_hat, gamma, order - 1))) < 1e-13
    # ... and not of the main order: the error estimate is not identically zero
    assert np.max(np.abs(_order_residuals(alpha, G, b_hat, gamma, order))) > 1e-6
    # the stage times and the ∂f/∂t weights are the row sums of α and Γ
    np.testing.assert_allclose(alpha.sum(axis=1), alpha_i, atol=1e-14)
    np.testing.assert_allclose(G.sum(axis=1), gamma_i, atol=1e-14)


@pytest.mark.parametrize("name", list(TABLES))
def test_tables_are_l_stable(name):
    A, C, M, E, _, gamma_i, _ = TABLES[name]
    alpha, G, b = _untransform(A, C, M, gamma_i[0])
    ones = np.ones(M.size)

    def stability(z):
        return 1.0 + z * (b @ np.linalg.solve(np.eye(M.size) - z * (alpha + G), ones))

    # A-stable: |R| ≤ 1 on the imaginary axis (R is analytic in the left half plane)
    for y in np.concatenate([-np.logspace(-3, 6, 200), np.logspace(-3, 6, 200)]):
        assert abs(stability(1j * y)) <= 1.0 + 1e-12
    # L-stable: R(z) → 0 as z → −∞
    assert abs(stability(-1e12)) < 1e-9
