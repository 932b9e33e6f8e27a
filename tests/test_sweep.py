"""`redesign sweep`: grids, per-point status, resumable output, both executors."""

import json

import pytest

from redesign import sweep
from redesign.errors import RedesignError

GRID = ["model.tau_e=0.05:0.3:2"]


def test_parse_grid_linspace_and_integers():
    axes = sweep.parse_grid(["model.tau_e=0.05:0.3:6", "design.samples=8:16:3"])
    assert axes[0][1][0] == 0.05 and axes[0][1][-1] == 0.3 and len(axes[0][1]) == 6
    assert axes[1][1] == [8, 12, 16] and all(isinstance(v, int) for v in axes[1][1])
    assert len(sweep.grid_points(axes)) == 18


@pytest.mark.parametrize("spec", ["model.tau_e", "model.tau_e=1:2", "=1:2:3", "a=x:2:3",
                                  "a=1:2:0", "a=1:inf:2", "a=1:2:2.5"])
def test_parse_grid_rejects(spec):
    with pytest.raises(RedesignError, match="--grid"):
        sweep.parse_grid([spec])


def test_failed_points_do_not_stop_the_sweep(tmp_path):
    """delta_d = 2 s > dt is invalid for one point; the other points are solved."""
    out = tmp_path / "s.csv"
    rows = sweep.run_sweep("p66-best-lag", ["model.delta_d=0:2:2"], out, executor="serial")
    statuses = {row["model.delta_d"]: row["status"] for row in rows}
    assert statuses == {0: "optimal", 2: "invalid"}
    assert "delta_d" in rows[1]["message"]
    back = sweep.read_rows(out)
    assert [r["status"] for r in back] == ["optimal", "invalid"]
    assert back[0]["lag_over_taurod"] == pytest.approx(rows[0]["lag_over_taurod"], rel=1e-15)
    assert not sweep._journal(out).exists()


def test_interrupted_sweep_resumes_without_redoing(tmp_path):
    """Stop after the first point: the journal keeps it; the rerun solves only the rest."""
    out = tmp_path / "s.csv"

    def stop_after_first(done, total, row):
        if row is not None:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        sweep.run_sweep("p66-best-lag", GRID, out, executor="serial", progress=stop_after_first)
    journal = sweep._journal(out).read_text().splitlines()
    assert len(journal) == 1
    first = json.loads(journal[0])
    seen = []
    rows = sweep.run_sweep("p66-best-lag", GRID, out, executor="serial",
                           progress=lambda d, t, row: seen.append(row))
    assert [r for r in seen if r is not None] and len([r for r in seen if r]) == 1
    assert rows[0] == first  # the journalled row is reused as it was, not recomputed
    assert len(sweep.read_rows(out)) == 2


def test_local_executor_matches_serial(tmp_path):
    serial = sweep.run_sweep("p66-best-lag", GRID, tmp_path / "a.csv", executor="serial")
    local = sweep.run_sweep("p66-best-lag", GRID, tmp_path / "b.csv", executor="local", jobs=2)
    for a, b in zip(serial, local):
        assert a["model.tau_e"] == b["model.tau_e"]
        assert a["lag_over_taurod"] == pytest.approx(b["lag_over_taurod"], rel=1e-9)


@pytest.mark.slow
def test_dask_local_cluster_and_parquet(tmp_path):
    """--executor dask without a scheduler starts a LocalCluster; parquet round trip."""
    out = tmp_path / "s.parquet"
    rows = sweep.run_sweep("p66-best-lag", GRID, out, executor="dask", jobs=1)
    back = sweep.read_rows(out)
    assert [r["status"] for r in back] == ["optimal", "optimal"]
    assert [r["model.tau_e"] for r in back] == [0.05, 0.3]
    assert back[1]["objective"] == pytest.approx(rows[1]["objective"], rel=1e-15)


def test_cli_sweep_bad_input(run_cli, tmp_path):
    code, _, err = run_cli("sweep", "p66-best-lag", "--grid", "model.tau_e=1:2", "-o",
                           str(tmp_path / "s.csv"))
    assert code == 2 and "PATH=START:STOP:COUNT" in err
    code, _, err = run_cli("sweep", "p66-best-lag", "--grid", "model.tau_e=0.1:0.2:2", "-o",
                           str(tmp_path / "s.txt"))
    assert code == 2 and ".csv or .parquet" in err
    code, _, err = run_cli("sweep", "p66-best-lag", "--grid", "model.tau_e=0.1:0.2:2", "-o",
                           str(tmp_path / "s.csv"), "--set", "model.bogus=1")
    assert code == 2 and "bogus" in err
    assert not (tmp_path / "s.csv").exists()


def test_cli_sweep_exit_code_reports_failed_points(run_cli, tmp_path):
    out = tmp_path / "s.csv"
    code, stdout, _ = run_cli("sweep", "p66-best-lag", "--grid", "model.delta_d=0:2:2", "-o",
                              str(out), "--jobs", "1")
    assert code == 1 and "1 invalid" in stdout and "1 optimal" in stdout


def test_a_batch_returns_its_rows_in_order(monkeypatch):
    """solve_points (a Dask task) solves its batch in order; solve_point itself never raises."""
    from redesign import sweep

    monkeypatch.setattr(sweep, "solve_point", lambda name, point, base: {"x": point["x"],
                                                                         "base": base})
    rows = sweep.solve_points([("p", {"x": i}, ("a=1",)) for i in (2, 0, 1)])
    assert rows == [{"x": 2, "base": ("a=1",)}, {"x": 0, "base": ("a=1",)},
                    {"x": 1, "base": ("a=1",)}]
