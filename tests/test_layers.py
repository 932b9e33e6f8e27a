"""The layers of docs/develop.md hold: import-linter's contracts in pyproject.toml."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_import_contracts_are_kept():
    """Every contract of [tool.importlinter] is kept (its known exceptions listed there);
    a new import against the layers, from plots into kinds, or from a method into a
    particular model fails here with import-linter's report of the chain."""
    linter = Path(sys.executable).with_name("lint-imports")
    run = subprocess.run([str(linter), "--no-cache"], cwd=ROOT, capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-2000:]
    assert "3 kept, 0 broken" in run.stdout


def test_a_new_violation_would_be_reported(tmp_path):
    """The check can fail: the same contracts on a copy of the package with one import
    added against the layers (analysis importing a kind) are broken."""
    import shutil

    copy = tmp_path / "redesign"
    shutil.copytree(ROOT / "redesign", copy, ignore=shutil.ignore_patterns("__pycache__"))
    (copy / "analysis" / "stray.py").write_text("from ..kinds import common  # noqa\n")
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    linter = Path(sys.executable).with_name("lint-imports")
    run = subprocess.run([str(linter), "--no-cache"], cwd=tmp_path, capture_output=True,
                         text=True, timeout=120, env={"PYTHONPATH": str(tmp_path)})
    assert run.returncode != 0
    assert "redesign.analysis.stray -> redesign.kinds.common" in run.stdout


#: Prints every pair of modules of ``redesign`` that import each other, but a package and
#: its own submodule (a package that imports its submodule on demand, whose submodule uses
#: the package's names, as ``models.p66`` and its compiled ``kernel``: not a cycle between
#: rooms). grimp builds the graph import-linter checks.
CYCLES_SCRIPT = """
import grimp
graph = grimp.build_graph("redesign", cache_dir=None)
for a in sorted(graph.modules):
    for b in sorted(graph.find_modules_directly_imported_by(a)):
        if a < b and a in graph.find_modules_directly_imported_by(b) \\
                and not b.startswith(a + "."):
            print(a, b)
"""


def _cycles(root):
    run = subprocess.run([sys.executable, "-c", CYCLES_SCRIPT], cwd=root, capture_output=True,
                         text=True, timeout=120, env={"PYTHONPATH": str(root)})
    assert run.returncode == 0, run.stderr[-2000:]
    return [tuple(line.split()) for line in run.stdout.splitlines()]


def test_no_import_cycles():
    """No two modules import each other: a new cycle fails here with the pair."""
    assert _cycles(ROOT) == []


def test_the_cycle_check_can_fail(tmp_path):
    """On a copy of the package with two modules importing each other, that pair is found."""
    import shutil

    copy = tmp_path / "redesign"
    shutil.copytree(ROOT / "redesign", copy, ignore=shutil.ignore_patterns("__pycache__"))
    (copy / "analysis" / "stray_a.py").write_text("from . import stray_b  # noqa\n")
    (copy / "analysis" / "stray_b.py").write_text("from . import stray_a  # noqa\n")
    assert _cycles(tmp_path) == [("redesign.analysis.stray_a", "redesign.analysis.stray_b")]
