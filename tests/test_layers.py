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


#: Pairs of modules that import each other, still to be untangled (docs/develop.md).
KNOWN_CYCLES = {
    ("redesign.analysis.delay", "redesign.analysis.extended"),
    ("redesign.api", "redesign.problems.loader"),
    ("redesign.design.min_norm_placement", "redesign.design.placement"),
    ("redesign.kinds.limit_cycle", "redesign.kinds.sampled_nonlinear_loop"),
    ("redesign.kinds.limit_cycle", "redesign.kinds.nonlinear_loop"),
}


def test_no_new_import_cycles():
    """No two modules import each other beyond the known pairs (grimp, the import graph
    import-linter builds): a new cycle fails here, an untangled one must leave the list."""
    import grimp

    graph = grimp.build_graph("redesign")
    cycles = {(a, b) for a in graph.modules for b in graph.find_modules_directly_imported_by(a)
              if a < b and a in graph.find_modules_directly_imported_by(b)}
    assert cycles == KNOWN_CYCLES
