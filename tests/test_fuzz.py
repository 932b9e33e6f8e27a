"""Fuzzing problem files and --set values: every run ends 0, 1 or 2, never a traceback."""

import string

import pytest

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


class _Budget(BaseException):
    """Raised by the alarm when one fuzz case runs past its wall-clock budget.

    A BaseException, so that the CLI's error handling cannot turn it into an exit code.
    """


#: Wall-clock budget of one fuzzed solve, s. The reduced bases below solve in
#: under 3 s here; a case that takes 20 s is a hang in the making.
CASE_BUDGET_S = 20

#: Every kind, on a base that solves quickly (the heavy tables cut down), so
#: that a mutation that stays valid costs seconds, not minutes.
SOLVE_BASES = {
    "p66-best-lag": [], "p66-min-spectral-radius": ["design.grid=[41, 41]"],
    "p66-lag-sweep": [], "p66-robust-redesign": ["design.grid=9", "design.design_grid=9"],
    "lst-lqr": [], "lst-lqr-sweep": [], "lst-inverse-lqr": ["design.table_rows=[]",
                                                           "design.scan=[1, 1]"],
    "lst-pole-placement": [], "lst-region-placement": [], "lst-digital-redesign": [],
    "ch5-double-integrator-h-bounds": [], "ex6-1-dynamic-controller": [],
    "ex6-2-discrete-dynamic-controller": [], "lst-output-feedback": [],
    "lst-optimal-h-weighting": ["design.law='A'", "design.T=[0.1]", "design.samples=500"],
    "lst-robust-h-weighting": ["design.T_range=[0.05, 0.1]"],
    "lst-limit-cycle": ["design.simulate=false"],
    "lst-limit-cycle-discrete": ["design.continuation=[]",
                                 "design.curves={n_phi=[3, 4], phi_points=2, n_zero=[10, 11]}"],
    "lst-sampling-period": ["design.simulate=false", "design.n_max=4", "design.phi_points=1"],
    "he1-static-hinf-tune": ["design.starts=1", "design.max_iterations=30"],
    "lst-simulate": ["design.cases=[{label = 'a', G = [5758.35, 1371.02, 0, 0], t_end = 1.0}]",
                     "design.plot=['a']"],
}




def _alarm(signum, frame):
    raise _Budget


def own_paths(name):
    """Dotted paths of the model and design fields a problem file sets (valid keys)."""
    import tomllib

    data = tomllib.loads((problems_dir() / f"{name}.toml").read_text())
    return sorted(f"{section}.{key}" for section in ("model", "design")
                  for key in data.get(section, {}) if key != "name")


#: Values near the ones the problems use: mutations that often stay valid and solve.
NEAR = ["0.1", "0.2", "0.5", "1.0", "2", "5", "0.05", "[0.1, 0.3]", "[1.0, 2.0]", "'A'", "'B'",
        "1e5", "[1, 1, 1, 1]", "4"]
NEAR_VALUES = st.sampled_from(NEAR)


@settings(max_examples=30, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(st.sampled_from(sorted(SOLVE_BASES)), st.data())
def test_fuzz_solve(capsys, name, data):
    """``solve`` on mutated overrides: exit 0, 1 or 2, one line on 2, within the budget.

    Paths are mostly the problem's own fields and values mostly near the ones
    the problems use, so that many mutations stay valid and really solve.
    """
    import signal

    paths = st.one_of(st.sampled_from(own_paths(name)), st.sampled_from(PATHS))
    overrides = data.draw(st.lists(st.tuples(paths, st.one_of(NEAR_VALUES, VALUES)),
                                   min_size=1, max_size=2))
    argv = ["solve", name]
    for value in SOLVE_BASES[name]:
        argv += ["--set", value]
    for path, value in overrides:
        argv += ["--set", f"{path}={value}"]
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(CASE_BUDGET_S)
    try:
        code = main(argv)
    except _Budget:
        raise AssertionError(f"{argv} ran past {CASE_BUDGET_S} s") from None
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    _, err = capsys.readouterr()
    assert code in (0, 1, 2), (argv, code, err)
    assert "Traceback" not in err and "internal error" not in err, (argv, err)
    if code == 2:
        assert len(err.strip().splitlines()) == 1, (argv, err)


@pytest.mark.parametrize("name", sorted(SOLVE_BASES))
def test_solve_bases_are_valid_and_cover_every_kind(name):
    """Each reduced base loads (so the fuzz mutates valid problems), and every kind has one."""
    from redesign.problems import load_problem
    from redesign.problems.registry import kind_names

    load_problem(name, SOLVE_BASES[name])
    kinds = {load_problem(n, SOLVE_BASES[n]).kind for n in SOLVE_BASES}
    assert kinds == set(kind_names())


def test_near_value_mutations_really_solve(capsys):
    """The fuzz is no exercise in rejection: its main mutation, a problem's own numeric
    field set to a number of NEAR_VALUES, stays valid and really solves (exit 0 or 1) in
    at least 5 of 12 draws, taken here by a seeded generator over the cheap bases
    (independent of the order the tests run in)."""
    import random
    import tomllib

    cheap = ["p66-best-lag", "p66-lag-sweep", "lst-lqr", "lst-lqr-sweep", "lst-pole-placement",
             "ex6-1-dynamic-controller", "ex6-2-discrete-dynamic-controller",
             "ch5-double-integrator-h-bounds"]
    numbers = [v for v in NEAR if v.replace(".", "").replace("e", "").isdigit()]

    def numeric_paths(name):
        data = tomllib.loads((problems_dir() / f"{name}.toml").read_text())
        return [p for p in own_paths(name) if isinstance(
            data[p.split(".")[0]][p.split(".")[1]], (int, float))]

    rng = random.Random(0)
    codes = []
    for _ in range(12):
        name = rng.choice([n for n in cheap if numeric_paths(n)])
        argv = ["solve", name, "--set", f"{rng.choice(numeric_paths(name))}={rng.choice(numbers)}"]
        codes.append(main(argv))
        capsys.readouterr()
    assert set(codes) <= {0, 1, 2}, codes
    assert sum(code in (0, 1) for code in codes) >= 5, codes
