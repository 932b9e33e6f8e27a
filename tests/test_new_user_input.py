"""Bad or awkward input from new users (issue 30): one line and exit 2, or an honest solve."""

import numpy as np
import pytest

from conftest import feedback_poles_40

SERVO = """
name = "{name}"
title = "servo, {kind}"
kind = "{kind}"
[model]
name = "state-space"
A = [[0, 1, 0], [0, -0.5, 2.0], [0, -4.0, -20.0]]
B = {B}
[design]
{design}
"""


def write(tmp_path, name, **fields):
    path = tmp_path / f"{name}.toml"
    path.write_text(SERVO.format(name=name, **fields))
    return str(path)


@pytest.mark.parametrize("expression, cause", [
    ("1/(k1-5)", "division by zero"), ("1/0", "division by zero"), ("0/0", "division by zero"),
    ("2**1024", "overflows"), ("9**9**9**9", "overflows"), ("10**10**10", "overflows"),
])
def test_expressions_that_divide_by_zero_or_overflow_are_bad_input(run_cli, expression, cause):
    code, _, err = run_cli("solve", "dc-motor-delay-radius", "--set",
                           f'model.feedback=[["{expression}", "k2", 0]]')
    assert code == 2
    assert f"model.feedback[0][0]: {cause}" in err or \
        (f"model.feedback[0][0]: '{expression}' {cause}" in err)
    assert err.count("\n") == 1


@pytest.mark.parametrize("text", [
    "x = " + "[" * 1000 + "]" * 1000,
    "x = " + "{a = " * 2000 + "1" + "}" * 2000,
    "[" + ".".join(["a"] * 3000) + "]",
    "x = " + "[" * 40 + "]" * 40,
])
def test_deeply_nested_toml_is_bad_input(run_cli, tmp_path, text):
    path = tmp_path / "deep.toml"
    path.write_text('name = "deep"\ntitle = "t"\nkind = "lqr"\n' + text + "\n")
    code, _, err = run_cli("show", str(path))
    assert code == 2
    assert "not valid TOML (nested deeper than 32 levels)" in err
    assert err.count("\n") == 1


def test_deeply_nested_override_is_bad_input(run_cli):
    code, _, err = run_cli("solve", "lst-lqr", "--set", "design.q=" + "[" * 1000 + "]" * 1000)
    assert code == 2 and "nested deeper than 32 levels" in err and err.count("\n") == 1


B_ZERO_COLUMN = "[[0, 0, 0, 0], [0, 1, 0, 0], [10, 0, 0, 1]]"  # column 3 zero, 1 and 4 parallel


def test_pole_placement_with_a_zero_input_column(run_cli, tmp_path):
    """B of rank 2 with four columns: placed through its independent input directions; the
    exported gain gives the poles (40 digits, mpmath.eig) and nothing to the dead input."""
    import json

    path = write(tmp_path, "servo-zero", kind="pole-placement", B=B_ZERO_COLUMN,
                 design="poles = [[-1, 0], [-2, 0], [-3, 0]]")
    code, out, err = run_cli("solve", path, "--json")
    assert code == 0, err
    G = np.array(json.loads(out)["gains"]["G"])
    np.testing.assert_array_equal(G[2], 0.0)
    A = np.array([[0, 1, 0], [0, -0.5, 2.0], [0, -4.0, -20.0]])
    poles = sorted(float(z.real) for z in feedback_poles_40(A, np.array(json.loads(B_ZERO_COLUMN)), G))
    np.testing.assert_allclose(poles, [-3, -2, -1], rtol=1e-12)


def test_region_placement_with_a_zero_input_column(run_cli, tmp_path):
    import json

    path = write(tmp_path, "servo-zero-region", kind="region-placement", B=B_ZERO_COLUMN,
                 design="region = {alpha = 0.5, zeta = 0.5, radius = 100}")
    code, out, err = run_cli("solve", path, "--json")
    assert code == 0, err
    result = json.loads(out)
    assert result["status"] in ("optimal", "feasible")
    poles = [complex(*p) for p in result["closed_loop"]["poles"]]
    assert max(p.real for p in poles) < -0.5
