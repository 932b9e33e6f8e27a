"""A regular (non-editable) install finds the named problems, and users' folders are searched."""

import os
from pathlib import Path
import subprocess
import sys
import sysconfig

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_wheel_ships_the_named_problems(tmp_path):
    wheels, target = tmp_path / "wheels", tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(wheels),
                    str(ROOT)], check=True, capture_output=True, timeout=300)
    wheel = next(wheels.glob("redesign-*.whl"))
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target",
                    str(target), str(wheel)], check=True, capture_output=True, timeout=300)
    # -S: no site processing, so the editable install of the checkout is not on the path;
    # the dependencies come from this environment's site-packages, the package from the wheel
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(target),
                                                         sysconfig.get_paths()["purelib"]])}
    code = ("import redesign, redesign.cli as c; from redesign.problems import problem_names;"
            "print(redesign.__file__); print(len(problem_names()));"
            "raise SystemExit(c.main(['solve', 'p66-best-lag']))")
    done = subprocess.run([sys.executable, "-S", "-c", code], capture_output=True, text=True,
                          env=env, cwd=tmp_path, timeout=300)
    assert done.returncode == 0, done.stderr
    where, count = done.stdout.splitlines()[:2]
    assert where.startswith(str(target))
    assert int(count) == len(list((ROOT / "problems").glob("*.toml")))
    assert "p66-best-lag: optimal" in done.stdout


def test_user_folders_are_searched_first(tmp_path, monkeypatch, run_cli):
    from redesign.problems import problem_names, problems_dir

    text = (problems_dir() / "p66-best-lag.toml").read_text()
    (tmp_path / "my-servo.toml").write_text(text.replace('name = "p66-best-lag"',
                                                         'name = "my-servo"'))
    monkeypatch.setenv("REDESIGN_PROBLEMS", str(tmp_path))
    assert "my-servo" in problem_names() and "p66-best-lag" in problem_names()
    code, out, _ = run_cli("solve", "my-servo")
    assert code == 0 and out.startswith("my-servo: optimal")


def test_the_package_list_has_every_package():
    """pyproject.toml lists the packages by hand (the named problems are mapped into
    redesign.problems.named from the top-level problems/ folder): every folder of the
    source with an __init__.py is in the list, and nothing else but that mapping."""
    import tomllib

    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    found = {".".join(p.parent.relative_to(ROOT).parts)
             for p in (ROOT / "redesign").rglob("__init__.py")}
    assert set(config["packages"]) == found | {"redesign.problems.named"}
    assert config["package-dir"] == {"redesign.problems.named": "problems"}
    assert list((ROOT / "problems").glob("*.toml"))
