"""CLI contract of DESIGN.md: commands, exit codes, JSON shape, bad input."""

import json
import os
from pathlib import Path
import subprocess
import sys
import tomllib

import pytest

from redesign.problems import problems_dir

REPO = Path(__file__).resolve().parents[1]


def test_list_names_every_problem(run_cli):
    code, out, _ = run_cli("list", "--json")
    assert code == 0
    names = {p["name"] for p in json.loads(out)}
    assert names == {p.stem for p in problems_dir().glob("*.toml")}


def test_solve_json_has_the_design_layout(cached_cli, run_cli):
    code, out, _ = run_cli("solve", "p66-min-spectral-radius", "--json")
    assert code == 0
    r = json.loads(out)
    for key in ("problem", "title", "kind", "status", "model", "gains", "objective",
                "closed_loop", "certificate", "tables", "solver", "provenance"):
        assert key in r
    assert r["status"] == "optimal"
    assert set(r["gains"]) == {"lag_over_taurod", "tau_th"}
    # one number for one quantity (the contract), and an independent route to it: the
    # largest modulus of the exported poles, to the float64 resolution of a triple root
    assert r["objective"]["value"] == r["closed_loop"]["spectral_radius"]
    poles = max(abs(complex(*p)) for p in r["closed_loop"]["poles"])
    assert poles == pytest.approx(r["objective"]["value"], rel=2e-4)
    assert r["objective"]["limit"] <= r["objective"]["value"]
    assert all(len(p) == 2 for p in r["closed_loop"]["poles"])  # [re, im]
    assert r["model"]["parameters"]["tau_e"] == 0.075
    assert len(r["provenance"]["sha256"]) == 64


def test_set_overrides_a_model_parameter(run_cli):
    code, out, _ = run_cli("solve", "p66-best-lag", "--set", "model.delta_d=0.0",
                           "--set", "model.tau_th=0.0", "--json")
    assert code == 0
    r = json.loads(out)
    assert r["model"]["parameters"]["delta_d"] == 0.0
    # fig3-dd0.0 configuration of the lag sweep: exact minimiser 0.01285
    assert r["gains"]["lag_over_taurod"] == pytest.approx(0.01285, abs=1e-5)
    assert r["provenance"]["overrides"] == ["model.delta_d=0.0", "model.tau_th=0.0"]


@pytest.mark.parametrize("fmt", ["json", "toml", "csv"])
def test_export_formats(run_cli, tmp_path, fmt):
    target = tmp_path / f"gains.{fmt}"
    code, _, _ = run_cli("export", "p66-best-lag", "--format", fmt, "-o", str(target))
    assert code == 0
    text = target.read_text()
    if fmt == "json":
        assert json.loads(text)["gains"]["lag_over_taurod"] == pytest.approx(0.12997, abs=1e-4)
    elif fmt == "toml":
        doc = tomllib.loads(text)
        assert doc["gains"]["lag_over_taurod"] == pytest.approx(0.12997, abs=1e-4)
        assert doc["provenance"]["problem_file"] == "problems/p66-best-lag.toml"
    else:
        header, row = text.strip().splitlines()
        assert header.startswith("problem,status,case,T,gain,row,column,value,unit")
        assert row.startswith("p66-best-lag,optimal,,,lag_over_taurod,,,0.1299")
    assert [p.name for p in tmp_path.iterdir()] == [target.name]  # no temporary left


def test_plot_writes_a_png(run_cli, tmp_path):
    target = tmp_path / "loci.png"
    code, _, _ = run_cli("plot", "p66-best-lag", "-o", str(target))
    assert code == 0
    assert target.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _named_selection(which):
    """(CLI arguments, names): ``--all``, or every named problem but the long ones (by name)."""
    from conftest import LONG_PROBLEMS

    names = sorted(p.stem for p in problems_dir().glob("*.toml"))
    if which == "all":
        return ["--all"], names
    names = [n for n in names if n not in LONG_PROBLEMS]
    return names, names


#: ``--all`` in the slow stage (it includes the long named problems), the others by name here.
SELECTIONS = [pytest.param("all", marks=pytest.mark.slow), "suite"]


@pytest.mark.parametrize("which", SELECTIONS)
def test_solve_all_writes_gains_and_summary(which, cached_cli, run_cli, tmp_path):
    arguments, names = _named_selection(which)
    # --jobs 1: the cached solves live in this process (workers would solve again)
    code, out, _ = run_cli("solve", *arguments, "--jobs", "1", "--out", str(tmp_path))
    assert code == 0
    from redesign.problems.registry import verified_statuses

    for name in names:
        result = json.loads((tmp_path / f"{name}.json").read_text())
        assert result["status"] in verified_statuses(result["kind"])
        assert name in out
    table = (tmp_path / "gains.csv").read_text()
    assert "p66-min-spectral-radius,optimal,,,tau_th,,,0.0734" in table
    # a problem whose answer is a table of gains is in gains.csv too, case by case
    assert 'lst-digital-redesign,optimal,"main, law A",0.01,G_W,,theta_v,5756.23' in table


@pytest.mark.parametrize("which", SELECTIONS)
def test_verify_all_passes(which, cached_cli, run_cli):
    arguments, names = _named_selection(which)
    code, out, _ = run_cli("verify", *arguments, "--jobs", "1")
    assert all(name in out for name in names)
    assert code == 0, out
    assert "MISMATCH" not in out


def test_verify_reports_a_mismatch(run_cli, tmp_path):
    text = (problems_dir() / "p66-best-lag.toml").read_text()
    bad = tmp_path / "p66-best-lag.toml"  # a problem file is named after its problem
    bad.write_text(text.replace("value = 0.15", "value = 0.45"))
    code, out, _ = run_cli("verify", str(bad))
    assert code == 1
    assert "MISMATCH gains.lag_over_taurod" in out


def write(tmp_path, text, name="p66-best-lag"):
    """A problem file in tmp_path named after its problem (``name``, as its text declares)."""
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return str(path)


GOOD = (problems_dir() / "p66-best-lag.toml").read_text()

BAD_INPUT = [
    (["solve", "p66-min-spectral-radus"], "did you mean p66-min-spectral-radius"),
    (["solve", "p66-best-lag", "--set", "model.tau_e=-1"], "model.tau_e: must be > 0"),
    (["solve", "p66-best-lag", "--set", "model.tau_x=1"], "model.tau_x: unknown parameter"),
    (["solve", "p66-best-lag", "--set", "model.tau_e=abc"], "not one TOML value"),
    (["solve", "p66-best-lag", "--set", "model.tau_e"], "expected PATH=VALUE"),
    (["solve", "p66-best-lag", "--set", "design.bounds.lag_over_taurod=[1, 0]"],
     "design.bounds.lag_over_taurod: must have low < high"),
    (["solve", "p66-best-lag", "--set", "design.starts=3"], "design.starts: unknown key"),
    (["solve", "p66-best-lag", "--set", "name='x'"], "only model.* and design.*"),
    (["solve", "p66-best-lag", "--set", "model.delta_d=2"], "model.delta_d: must be <= dt"),
    (["solve", "p66-best-lag", "--set", "design.variables=['tau_e', 'tau_e']"],
     "design.variables: lists a parameter twice"),
    (["plot", "p66-best-lag", "-o", "x.gif"], "must end in .png, .svg, .pdf"),
    (["solve", "lst-lqr", "--set", "design.q=[1, 2, 3]"], "design.q: must be a list of 4 numbers"),
    (["solve", "lst-lqr", "--set", "design.r=0"], "design.r: must be > 0"),
    (["solve", "lst-lqr", "--set", "design.T=-0.1"], "design.T: must be > 0"),
    (["solve", "lst-lqr", "--set", "model.k_i=0"], "model.k_i: must be > 0"),
    (["solve", "lst-inverse-lqr", "--set", "design.G=[1, 2, 3, 4]", "--set", "design.law='A'"],
     "design.law: give either design.G or design.law"),
    (["solve", "lst-inverse-lqr", "--set", "design.law='D'"], "design.law: must be one of A, B, C"),
    (["solve", "lst-pole-placement", "--set", "design.poles=[[-1, 1], [-2, 0], [-3, 0], [-4, 0]]"],
     "design.poles: pole -1+1j has no conjugate"),
    (["solve", "lst-pole-placement", "--set", "design.poles=[[-1, 0]]"], "need 4 poles"),
    (["solve", "lst-region-placement", "--set", "design.region.zeta=1.0"],
     "design.region.zeta: must be < 1"),
    (["solve", "lst-region-placement", "--set", "design.region.alpha=700.0"],
     "design.region.alpha: must be < design.region.radius"),
    (["solve", "lst-digital-redesign", "--set", "design.T=-0.1"], "design.T: must be > 0"),
    (["solve", "lst-digital-redesign", "--set", "design.T=[0.1, 0]"], "design.T[1]: must be > 0"),
    (["solve", "lst-digital-redesign", "--set", "design.H=[1, 1]"],
     "design.H: must be a list of 4 numbers"),
    (["solve", "lst-digital-redesign", "--set", "design.H=[0, 0, 0, 0]"],
     "design.H: must not be all zero"),
    (["solve", "lst-digital-redesign", "--set", "design.G0=[1, 2, 3, 4]"],
     "design.law: give either design.G0 or design.law"),
    (["solve", "lst-optimal-h-weighting", "--set", "design.r_max=1.5"],
     "design.r_max: must be < 1"),
    (["solve", "lst-optimal-h-weighting", "--set", "design.objective='fast'"],
     "design.objective: must be one of"),
    (["solve", "ch5-double-integrator-h-bounds", "--set", "design.T=0"], "design.T: must be > 0"),
    (["solve", "lst-lqr", "--set", "design.q=[1e308, 1, 1, 1]"],
     "design.q[0]: magnitude must be <= 1e+15"),
    (["solve", "lst-digital-redesign", "--set", "design.T=1e308"],
     "design.T: magnitude must be <= 10000"),
    (["solve", "lst-pole-placement", "--set", "design.poles=[[1e308, 0], [-1, 0], [-2, 0], [-3, 0]]"],
     "design.poles[0][0]: magnitude must be <= 1e+09"),
]


@pytest.mark.parametrize("argv, message", BAD_INPUT, ids=[" ".join(a) for a, _ in BAD_INPUT])
def test_bad_input_exits_2_with_one_line(run_cli, argv, message):
    code, out, err = run_cli(*argv)
    assert code == 2
    assert message in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


FILE_ERRORS = [
    (GOOD.replace('kind = "min-spectral-radius"', 'kind = "min-radius"'), "kind: must be one of"),
    (GOOD.replace("[design]", "[design]\nstart = 1"), "design.start: unknown key"),
    (GOOD.replace("tau_e = 0.075", "tau_e = '0.075'"), "model.tau_e: must be a number"),
    (GOOD.replace("tol = 0.05", "tol = -1", 1), "reference[0].tol: must be > 0"),
    (GOOD + "\n[[reference]]\nsource = 'x'\n", "reference[2].quantity: missing required key"),
    (GOOD.replace('name = "p66"', 'name = "apollo"'), "model.name: unknown model"),
    ("this is = = not toml", "not valid TOML"),
]


@pytest.mark.parametrize("text, message", FILE_ERRORS, ids=[m for _, m in FILE_ERRORS])
def test_bad_problem_files(run_cli, tmp_path, text, message):
    path = write(tmp_path, text)
    code, _, err = run_cli("solve", path)
    assert code == 2
    assert path in err and message in err


def test_failed_export_leaves_no_file(run_cli, tmp_path):
    target = tmp_path / "out.json"
    code, _, _ = run_cli("export", "p66-best-lag", "--set", "model.tau_e=0", "-o", str(target))
    assert code == 2
    assert not target.exists() and list(tmp_path.iterdir()) == []


def test_module_entry_point_and_lazy_imports():
    # `python -m redesign list` works and does not import the heavy libraries.
    code = ("import sys, runpy; sys.argv = ['redesign', 'list'];\n"
            "try:\n    runpy.run_module('redesign', run_name='__main__')\n"
            "except SystemExit as e:\n    assert e.code == 0\n"
            "heavy = {'casadi', 'cvxpy', 'matplotlib', 'control', 'scipy'} & set(sys.modules)\n"
            "assert not heavy, heavy")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=REPO, env={**os.environ})
    assert proc.returncode == 0, proc.stderr
    assert "p66-min-spectral-radius" in proc.stdout


def test_unverified_optimum_is_failed_with_exit_1(run_cli, monkeypatch):
    from redesign.design import spectral

    real = spectral.verify_optimum

    def refuting(*args, **kwargs):
        checks, best = real(*args, **kwargs)
        return checks + [{"name": "injected refutation", "passed": False, "value": None,
                          "detail": "test"}], best

    monkeypatch.setattr(spectral, "verify_optimum", refuting)
    code, out, _ = run_cli("solve", "p66-best-lag", "--json")
    assert code == 1
    result = json.loads(out)
    assert result["status"] == "failed" and "injected refutation" in result["message"]


def test_discrete_lqr_by_set(run_cli):
    code, out, _ = run_cli("solve", "lst-lqr", "--set", "design.T=0.1", "--json")
    assert code == 0
    r = json.loads(out)
    assert r["closed_loop"]["domain"] == "z" and r["closed_loop"]["T"] == 0.1
    assert max(abs(complex(*p)) for p in r["closed_loop"]["poles"]) < 1.0


def test_inverse_lqr_of_an_optimal_law_is_feasible_with_q(run_cli):
    code, out, _ = run_cli("solve", "lst-inverse-lqr", "--set", "design.law='C'",
                           "--set", "design.scan=[0, 0]", "--set", "design.table_rows=[]",
                           "--json")
    assert code == 0
    r = json.loads(out)
    assert r["status"] == "feasible"
    Q = r["certificate"]["Q"]
    assert len(Q) == 4 and all(len(row) == 4 for row in Q)
    assert r["certificate"]["recovery_error"] < 1e-4


def test_unstable_gain_is_infeasible_with_a_reason(run_cli):
    code, out, _ = run_cli("solve", "lst-inverse-lqr", "--set", "design.G=[1e5, 10, 0, 0]",
                           "--set", "design.scan=[0, 0]", "--json")
    assert code == 0  # a verified answer: unstable, so optimal for no Q >= 0
    r = json.loads(out)
    assert r["status"] == "infeasible"
    assert "not asymptotically stable" in r["certificate"]["reason"]


def test_unreachable_region_fails_cleanly(run_cli):
    code, out, err = run_cli("solve", "lst-region-placement", "--set",
                             "design.region={alpha = 599.0, zeta = 0.999, radius = 600.0}", "--json")
    assert code == 1
    assert json.loads(out)["status"] in ("failed", "infeasible") and "Traceback" not in err


def test_singular_weighting_gives_a_row_status(run_cli, tmp_path):
    # double integrator, T = 1: theta = [0.5, 1], so H = [2, -1] has H theta = 0 exactly;
    # the sweep reports that row and carries on with T = 0.5
    path = write(tmp_path, """
name = "singular"
title = "singular weighting"
kind = "digital-redesign"
[model]
name = "double-integrator"
[design]
G0 = [2.0, 3.0]
E0 = 2.0
H = [2.0, -1.0]
T = [1.0, 0.5]
""", name="singular")
    code, out, err = run_cli("solve", path, "--json")
    assert code == 1 and "Traceback" not in err
    rows = json.loads(out)["tables"]["redesign"]["rows"]
    assert "singular" in rows[0][4] and rows[1][4] == "ok"


EXTREMES = [
    ["lst-lqr", "--set", "model.k_i=1e15"],
    pytest.param(["lst-region-placement", "--set", "design.region.radius=1e9"],
                 marks=pytest.mark.slow),  # a region placement of two seconds
    ["lst-digital-redesign", "--set", "design.T=1e4", "--set", "design.cases=[]"],
    ["lst-inverse-lqr", "--set", "design.G=[1e12, 1, 0, 0]", "--set", "design.scan=[0, 0]",
     "--set", "design.table_rows=[]"],
    ["p66-best-lag", "--set", "model.tau_e=1e-300"],
    ["lst-pole-placement", "--set", "design.poles=[[-1e9, 0], [-1, 0], [-2, 0], [-3, 0]]",
     "--set", "design.cases=[]"],
]


@pytest.mark.parametrize("argv", EXTREMES, ids=[
    " ".join(a.values[0] if hasattr(a, "values") else a) for a in EXTREMES])
def test_extreme_but_valid_values_end_cleanly(run_cli, argv):
    # valid inputs at the edge of double precision: a verified answer or a failed solve
    # (exit 1 with one line), never a crash
    code, _, err = run_cli("solve", *argv)
    assert code in (0, 1)
    assert "Traceback" not in err and "internal error" not in err
    assert len(err.strip().splitlines()) <= 1


def test_show_prints_a_problem_file_that_loads_again(run_cli, tmp_path):
    code, out, _ = run_cli("show", "p66-best-lag", "--set", "model.tau_e=0.1")
    assert code == 0
    path = tmp_path / "p66-best-lag.toml"
    path.write_text(out)
    from redesign.problems import load_problem

    again = load_problem(str(path))
    assert again.model_params["tau_e"] == 0.1 and len(again.references) == 2


def test_verify_takes_overrides_for_one_problem(run_cli):
    code, out, _ = run_cli("verify", "p66-best-lag", "--set", "model.tau_e=0.1", "--jobs", "1")
    assert code == 0 and "p66-best-lag: status optimal" in out
    code, _, err = run_cli("verify", "--set", "model.tau_e=0.1")
    assert code == 2 and "--set applies to one problem" in err


def test_summary_shows_the_certificate(run_cli):
    code, out, _ = run_cli("solve", "lst-inverse-lqr", "--set", 'design.law="C"',
                           "--set", "design.table_rows=[]", "--set", "design.scan=[0, 0]")
    assert code == 0 and "certificate Q = [[" in out


def test_report_needs_an_output(run_cli, tmp_path):
    code, _, _ = run_cli("report")
    assert code == 2


def test_exports_round_trip_as_structured_data(run_cli, tmp_path):
    """TOML reloads to the same gains and cases; every CSV row is complete and numeric."""
    import csv

    from conftest import solved

    _, result = solved("lst-digital-redesign")
    from redesign.export import CSV_COLUMNS, render

    data = result.to_dict()
    doc = tomllib.loads(render(data, "toml"))
    assert doc["schema"] == "redesign-export/1"
    assert len(doc["cases"]) == len(data["cases"]) > 10
    assert doc["cases"][0]["gains"]["G_W"] == data["cases"][0]["gains"]["G_W"]
    assert doc["names"]["states"] == ["theta_v", "omega_v", "x3", "x4"]
    rows = list(csv.DictReader(render(data, "csv").splitlines()))
    assert rows and all(list(r) == CSV_COLUMNS for r in rows)
    assert all(float(r["value"]) == float(r["value"]) for r in rows)  # numbers, no NaN
    per_case = {(r["case"], r["T"]) for r in rows}
    assert len(per_case) == len(data["cases"])
    # units where the model declares both ends: the servo's voltage per rad
    code, out, _ = run_cli("export", "dc-motor-lqr", "--format", "csv")
    units = [line.split(",")[8] for line in out.splitlines()[1:]]
    assert units == ["V/rad", "V/(rad/s)", "V/A"]


def test_progress_is_line_based_in_a_log_and_quiet_on_request(cached_cli, run_cli):
    code, _, err = run_cli("verify", "p66-best-lag", "lst-lqr", "--jobs", "1")
    lines = err.strip().splitlines()
    assert code == 0 and len(lines) == 2
    assert lines[0].startswith("redesign: verify [1/2] p66-best-lag: ok (")
    assert lines[1].startswith("redesign: verify [2/2] lst-lqr: ok (")
    code, _, err = run_cli("--quiet", "verify", "p66-best-lag", "lst-lqr", "--jobs", "1")
    assert code == 0 and err == ""


@pytest.mark.slow  # a solve of several seconds
def test_one_long_solve_reports_its_stages(run_cli):
    """A single solve shows its table rows as they finish (a log: one line each here, as
    the first and last always print), and nothing with --quiet."""
    argv = ["solve", "lst-optimal-h-weighting", "--set", 'design.law="C"', "--set",
            "design.T=[0.1, 0.25]"]
    code, _, err = run_cli(*argv)
    lines = err.strip().splitlines()
    assert code == 0
    assert lines[0].startswith("redesign: lst-optimal-h-weighting: schedule [1/2] law C, T = 0.1 (")
    assert lines[-1].startswith("redesign: lst-optimal-h-weighting: schedule [2/2] law C, "
                                "T = 0.25 (")
    code, _, err = run_cli("--quiet", *argv)
    assert code == 0 and err == ""


def test_several_problems_solve_in_worker_processes_as_alone(run_cli, tmp_path):
    """solve NAME NAME --jobs 2: each problem in a worker process, the summary and
    gains.csv in the order asked, and the exported results equal to those of a
    serial run (the solves are deterministic)."""
    names = ["dc-motor-lqr", "cart-pole-lqr", "lst-pole-placement"]
    outputs = {}
    for jobs in ("1", "2"):
        out_dir = tmp_path / jobs
        code, _, _ = run_cli("solve", *names, "--jobs", jobs, "--out", str(out_dir))
        assert code == 0
        outputs[jobs] = {n: json.loads((out_dir / f"{n}.json").read_text()) for n in names}
        rows = (out_dir / "gains.csv").read_text().splitlines()[1:]
        assert [r.split(",")[0] for r in rows if r] == sorted(
            [r.split(",")[0] for r in rows if r], key=names.index)
    for n in names:
        assert outputs["1"][n]["gains"] == outputs["2"][n]["gains"]
        assert outputs["1"][n]["status"] == outputs["2"][n]["status"] == "optimal"
