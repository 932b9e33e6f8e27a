"""The Python API: every code block of docs/api.md runs, and the API agrees with the CLI."""

from pathlib import Path
import re

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import redesign

DOC = Path(__file__).resolve().parents[1] / "docs" / "api.md"
BLOCKS = re.findall(r"```python\n(.*?)```", DOC.read_text(), re.S)


def test_the_api_page_has_examples():
    assert len(BLOCKS) >= 5


#: Examples that say they solve for a few seconds run in the slow stage.
EXAMPLES = [pytest.param(i, marks=[pytest.mark.slow] if "a solve of a few seconds" in block
                         else []) for i, block in enumerate(BLOCKS)]


@pytest.mark.parametrize("index", EXAMPLES)
def test_api_examples_run(index, capsys):
    exec(compile(BLOCKS[index], f"{DOC.name} block {index + 1}", "exec"), {})


def test_public_names_are_listed_and_lazy():
    import subprocess
    import sys

    assert set(redesign.__all__) <= set(dir(redesign))
    code = "import redesign, sys; print('control' in sys.modules, 'casadi' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True).stdout
    assert out.split() == ["False", "False"]


def test_public_api_is_documented_typed_and_one_list():
    """In the manner of scipy's test_public_api: every name of redesign.__all__ is in
    the table of docs/api.md, resolves, and has annotated parameters and return; the
    names the type checker sees (the TYPE_CHECKING imports of redesign/__init__.py) are
    exactly the lazy ones; nothing else public is exported."""
    import ast
    import inspect

    page = DOC.read_text()
    source = (Path(redesign.__file__)).read_text()
    typed = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for stmt in node.body:
                typed |= {alias.name for alias in stmt.names}
    assert typed == set(redesign.__all__)
    exported = {n for n in dir(redesign) if not n.startswith("_")
                and not inspect.ismodule(getattr(redesign, n))}  # submodules: implementation
    assert exported == set(redesign.__all__)
    for name in redesign.__all__:
        assert f"`{name}" in page, name
        obj = getattr(redesign, name)
        if inspect.isclass(obj):
            assert obj.__annotations__, name  # dataclass fields
            continue
        signature = inspect.signature(obj)
        assert signature.return_annotation is not inspect.Signature.empty, name
        for parameter in signature.parameters.values():
            assert parameter.annotation is not inspect.Parameter.empty, (name, parameter.name)


def test_api_and_cli_give_the_same_result(run_cli):
    import json

    code, out, _ = run_cli("solve", "dc-motor-lqr", "--json")
    assert code == 0
    assert json.loads(out)["gains"] == redesign.solve("dc-motor-lqr").gains


def test_plant_tuple_and_statespace_agree():
    import control

    A, B = [[0, 1], [-2, -3]], [[0], [1]]
    by_tuple = redesign.solve(redesign.problem("lqr", (A, B), {"q": [1, 2]}))
    by_ss = redesign.solve(redesign.problem("lqr", control.ss(A, B, np.eye(2), 0),
                                            {"q": [1, 2]}))
    np.testing.assert_allclose(by_tuple.gains["G"], by_ss.gains["G"], rtol=1e-12)


def test_bad_plant_is_a_clear_error():
    with pytest.raises(ValueError, match="plant must be a control.StateSpace"):
        redesign.problem("lqr", "not a plant")
    with pytest.raises(ValueError, match="model.B: must have 2 rows"):
        redesign.problem("lqr", ([[0, 1], [0, 0]], [[1]]))


def test_overrides_accept_python_lists_and_strings():
    """A dict of Python values overrides as ``--set`` would, long arrays included."""
    import redesign

    periods = [0.01, 0.02, 0.05, 0.1, 0.15, 0.2, 0.25, 0.5]
    problem = redesign.load("lst-optimal-h-weighting",
                            overrides={"design.T": periods, "design.law": "B"})
    assert problem.design["T"] == periods
    assert [law for _, _, law in problem.design["laws"]] == ["B"]


@given(st.recursive(st.one_of(st.booleans(), st.integers(-10 ** 6, 10 ** 6),
                              st.floats(allow_nan=False), st.text(max_size=8)),
                    lambda inner: st.one_of(st.lists(inner, max_size=4),
                                            st.dictionaries(st.from_regex(r"[a-z_]{1,6}",
                                                                          fullmatch=True),
                                                            inner, max_size=3)),
                    max_leaves=12))
@settings(max_examples=200, deadline=None)
def test_override_values_are_one_line_toml(value):
    """Any value a Python caller passes becomes one TOML value that reads back as itself."""
    import tomllib

    from redesign.api import _toml_value as toml_value

    text = toml_value(value)
    assert "\n" not in text and "\r" not in text  # escaped, never a line break
    assert tomllib.loads(f"v = {text}")["v"] == value
