"""Minimal realisations of transfer-function matrices (redesign.analysis.realisation)."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from redesign.analysis.canonical import controllability_matrix
from redesign.analysis.realisation import minimal_realisation


def frequency_error(num, den, realised, points=(0.13, 1.1, 4.7)):
    """Largest relative error of C (sI - A)^-1 B + D against the elements at s = j w."""
    A, B, C, D = realised
    worst = 0.0
    for w in points:
        s = 1j * w
        H = C @ np.linalg.solve(s * np.eye(A.shape[0]) - A, B) + D
        for i, row in enumerate(num):
            for j, n in enumerate(row):
                ref = np.polyval(n, s) / np.polyval(den[i][j], s)
                worst = max(worst, abs(H[i, j] - ref) / max(abs(ref), 1e-12))
    return worst


@pytest.mark.parametrize("num, den, degree", [
    ([[[1]], [[1]]], [[[1, 1]], [[1, 2]]], 2),        # the two outputs
    ([[[1], [1]]], [[[1, 1], [1, 1]]], 1),            # one pole shared by two inputs
    ([[[1]], [[1]]], [[[1, 1]], [[1, 1]]], 1),        # ... by two outputs
    ([[[1], [1]], [[1], [1]]], [[[1, 1], [1, 1]], [[1, 1], [1, 1]]], 1),  # rank-1 residue
    ([[[1], [0]], [[0], [1]]], [[[1, 1], [1]], [[1], [1, 1]]], 2),        # diag: rank 2
    # (s+2)/((s+1)(s+2)) cancels inside an element; McMillan degree 4 (poles -1 twice, -2, -3)
    ([[[1, 2], [1]], [[1], [3, 1]]], [[[1, 3, 2], [1, 1]], [[1, 2], [1, 4, 3]]], 4),
])
def test_order_is_the_mcmillan_degree(num, den, degree):
    A, B, C, D = realised = minimal_realisation(num, den)
    assert A.shape == (degree, degree)
    assert frequency_error(num, den, realised) <= 1e-12


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), p=st.integers(1, 3), m=st.integers(1, 3))
def test_random_matrices_are_realised_minimally(seed, p, m):
    """Random proper elements with poles drawn from a small set (so that they repeat
    across elements): the realisation matches every element to 1e-9 relative on the
    imaginary axis, and is controllable and observable (full-rank controllability and
    observability matrices, scaled columns, tolerance 1e-9)."""
    rng = np.random.default_rng(seed)
    pool = [-0.5, -1.0, -2.0, -3.0]
    num, den = [], []
    for _ in range(p):
        nrow, drow = [], []
        for _ in range(m):
            poles = rng.choice(pool, size=rng.integers(1, 3), replace=False)
            d = np.poly(poles)
            nrow.append(list(rng.normal(size=rng.integers(1, d.size + 1))))
            drow.append(list(d))
        num.append(nrow)
        den.append(drow)
    A, B, C, D = realised = minimal_realisation(num, den)
    assert frequency_error(num, den, realised) <= 1e-9
    n = A.shape[0]
    for M in (controllability_matrix(A, B), controllability_matrix(A.T, C.T)):
        M = M / np.maximum(np.linalg.norm(M, axis=0), 1e-300)
        assert np.linalg.matrix_rank(M, tol=1e-9) == n


def test_problem_file_with_two_outputs_solves(run_cli, tmp_path):
    import json

    path = tmp_path / "two-outputs.toml"
    path.write_text('name = "two-outputs"\ntitle = "t"\nkind = "lqr"\n[model]\n'
                    'name = "transfer-function"\nnum = [[[1]], [[1]]]\n'
                    'den = [[[1, 1]], [[1, 2]]]\n[design]\nq = [1, 1]\nr = 1\n')
    code, out, err = run_cli("solve", str(path), "--json")
    assert code == 0, err
    poles = sorted(complex(*z).real for z in json.loads(out)["closed_loop"]["poles"])
    # LQR of the realised pair: its A has the plant's poles -1, -2 (stable), so the
    # optimal loop is faster than both
    assert poles[-1] < -1.0


def test_api_takes_a_mimo_transfer_function():
    import control

    import redesign

    G = control.tf([[[1], [2, 1]]], [[[1, 1], [1, 3, 2]]], inputs=["a", "b"], outputs=["y"])
    table = redesign.model_table(G)
    A = np.array(table["A"])
    assert A.shape == (2, 2)
    assert sorted(np.linalg.eigvals(A).real) == pytest.approx([-2.0, -1.0])
    assert table["inputs"] == ["a", "b"] and table["outputs"] == ["y"]
