"""Fuzzing problem files and --set values: every run ends 0, 1 or 2, never a traceback."""

import string

from hypothesis import HealthCheck, given, settings, strategies as st

from redesign.cli import main
from redesign.problems import problems_dir

PATHS = ["model.tau_e", "model.delta_d", "model.tau_th", "model.taurod", "model.dt",
         "model.lag_over_taurod", "model.name", "design.variables", "design.bounds",
         "design.bounds.lag_over_taurod", "design.grid", "design.starts_per_axis",
         "design.random_starts", "design", "model", "kind", "design.bounds.tau_th",
         "model.tau_e.x", "design.q", "design.r", "design.T", "design.G", "design.law",
         "design.poles", "design.cases", "design.region", "design.region.zeta", "model.k_i",
         "model.j_v", "design.rows", "design.scan", "design.H", "design.G0", "design.E0",
         "design.objective", "design.r_max", "design.gain_limit", "design.T_range",
         "design.samples", "design.beta", "design.outputs", "design.p", "design.pole_factor",
         "design.horizon", "design.uncertainty", "design.uncertainty.tau_e", "design.compare",
         "design.design_grid", "design.uncertainty.j_v", "design.gain_limit", "design.gamma",
         "design.n", "design.phi_deg", "design.initial", "design.box", "design.box.T",
         "design.box.omega", "design.starts", "design.gammas", "design.simulate",
         "design.simulate.theta_v0", "design.continuation", "design.curves", "design.samplers",
         "design.n_max", "design.phi_points", "design.amplitude", "design.plot", "model.t_gfo"]
NAMES = ["p66-best-lag", "lst-lqr", "lst-inverse-lqr", "lst-pole-placement",
         "lst-region-placement", "lst-lqr-sweep", "p66-lag-sweep", "lst-digital-redesign",
         "ch5-double-integrator-h-bounds", "lst-optimal-h-weighting",
         "ex6-1-dynamic-controller", "ex6-2-discrete-dynamic-controller", "lst-output-feedback",
         "p66-robust-redesign", "lst-robust-h-weighting", "lst-limit-cycle",
         "lst-limit-cycle-discrete", "lst-sampling-period", "lst-simulate"]
VALUES = st.sampled_from([
    "nan", "inf", "-inf", "-1", "0", "1e308", "-1e308", "1e-320", "'text'", "[]", "[1]",
    "[1, 2, 3]", "['a']", "true", "{}", "{a = 1}", "[0.5, 0.1]", "[-1e9, 1e9]", "3",
    "100000", "[3]", "['lag_over_taurod']", "['tau_e']", "0.3", "[[1, 2]]", "1979-05-27",
    "", "=", "'", "[", "0x10", "'A'", "'Z'", "[[-1, 0], [-2, 0], [-3, 1], [-3, -1]]",
    "[[-1, 1]]", "{alpha = 1.0}", "{zeta = 2.0}", "[1, 1, 1, 1]", "[[1, 1]]", "[0, 0]",
    "['theta_v']", "['x3']", "['y', 'y']", "[[0.1], [0.2, 0.3]]", "[0.15, 0.0]",
    "2", "[20, 18]", "{T = [0.1, 1.0]}", "[[{n = 3}]]", "{n_phi = [3, 2]}", "false",
    "[{label = 'a', law = 'A'}]", "[4.0, 1e-5]",
])


def run(argv, capsys):
    code = main(argv)
    _, err = capsys.readouterr()
    assert code in (0, 1, 2), (argv, code, err)
    assert "Traceback" not in err
    return code


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.sampled_from(NAMES),
       st.lists(st.tuples(st.sampled_from(PATHS), VALUES), min_size=1, max_size=3))
def test_fuzz_set_values(capsys, name, overrides):
    argv = ["show", name]
    for path, value in overrides:
        argv += ["--set", f"{path}={value}"]
    run(argv, capsys)


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.sampled_from(NAMES),
       st.lists(st.tuples(st.integers(0, 10 ** 6), st.integers(0, 8),
                          st.text(string.printable, max_size=6)), min_size=1, max_size=4))
def test_fuzz_problem_file_text(tmp_path_factory, capsys, name, edits):
    text = (problems_dir() / f"{name}.toml").read_text()
    for position, length, insert in edits:
        position %= max(len(text), 1)
        text = text[:position] + insert + text[position + length:]
    path = tmp_path_factory.mktemp("fuzz") / f"{name}.toml"
    path.write_text(text)
    run(["show", str(path)], capsys)
