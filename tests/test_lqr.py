"""LQR gains with a cross weight N against routes that share nothing with scipy's Riccati
solvers: value iteration (discrete) and Kleinman's Newton iteration on Lyapunov
equations (continuous)."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from redesign.design.lqr import dlqr_gain, lqr_gain


def _problem(seed, n, m, discrete):
    """A random pair, Q > 0, R > 0 and a cross weight N with |N| = sqrt(q r) / 2 (q, r
    the smallest eigenvalues of Q and R), so that Q - N R^-1 N' >= 3 q / 4 > 0: the cost
    stays convex."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n)) * (0.5 if discrete else 1.0)
    B = rng.normal(size=(n, m))
    M = rng.normal(size=(n, n))
    Q = np.eye(n) + 0.1 * M @ M.T
    R = np.eye(m) * rng.uniform(0.5, 2.0)
    N = rng.normal(size=(n, m))
    q, r = np.linalg.eigvalsh(Q).min(), np.linalg.eigvalsh(R).min()
    N *= 0.5 * np.sqrt(q * r) / np.linalg.norm(N, 2)
    return A, B, Q, R, N


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 4), m=st.integers(1, 2))
def test_discrete_cross_weight_is_value_iteration(seed, n, m):
    """P_{k+1} = Q + phi'P phi - (phi'P theta + N)(R + theta'P theta)^-1 (theta'P phi + N')
    from P = Q until it stops changing (pure numpy), then the gain: the same as dlqr_gain
    with N to 1e-8 relative (the iteration converges to ~1e-13; the tolerance allows
    for a slow contraction). Flipping the sign of N changes the gain by O(|N|)."""
    A, B, Q, R, N = _problem(seed, n, m, discrete=True)
    P = Q.copy()
    for _ in range(20_000):
        K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A + N.T)
        new = Q + A.T @ P @ A - (A.T @ P @ B + N) @ K
        if np.abs(new - P).max() <= 1e-14 * np.abs(P).max():
            break
        P = new
    G_iter = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A + N.T)
    G, P_are = dlqr_gain(A, B, Q, R, N)
    assert np.abs(G - G_iter).max() <= 1e-8 * max(np.abs(G).max(), 1.0)
    assert np.abs(P_are - P).max() <= 1e-8 * np.abs(P).max()


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 4), m=st.integers(1, 2))
def test_continuous_cross_weight_is_kleinmans_iteration(seed, n, m):
    """Newton's iteration on the Riccati equation (Kleinman 1968), each step a Lyapunov
    equation of the closed loop A - B G_k, from a stabilising gain (placed poles):
    the same gain and P as lqr_gain with N, to 1e-8 relative."""
    import control
    from scipy.linalg import solve_continuous_lyapunov

    A, B, Q, R, N = _problem(seed, n, m, discrete=False)
    place = control.place if m > 1 else control.acker
    G = np.atleast_2d(place(A, B, -1.0 - np.arange(n)))
    for _ in range(100):
        Acl = A - B @ G
        P = solve_continuous_lyapunov(Acl.T, -(Q - N @ G - G.T @ N.T + G.T @ R @ G))
        new = np.linalg.solve(R, B.T @ P + N.T)
        if np.abs(new - G).max() <= 1e-13 * max(np.abs(new).max(), 1.0):
            G = new
            break
        G = new
    G_are, P_are = lqr_gain(A, B, Q, R, N)
    assert np.abs(G_are - G).max() <= 1e-8 * max(np.abs(G).max(), 1.0)
    assert np.abs(P_are - P).max() <= 1e-8 * max(np.abs(P).max(), 1.0)


def test_the_cross_weight_matters():
    """The checks above can fail: with N the gain differs from the one with -N."""
    A, B, Q, R, N = _problem(3, 3, 2, discrete=True)
    assert np.abs(dlqr_gain(A, B, Q, R, N)[0] - dlqr_gain(A, B, Q, R, -N)[0]).max() > 1e-3
    assert np.abs(lqr_gain(A, B, Q, R, N)[0] - lqr_gain(A, B, Q, R, -N)[0]).max() > 1e-3
