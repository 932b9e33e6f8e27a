"""A user's linear part with a library element: harmonic balance against independent routes."""

import json

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from redesign.analysis import describing
from redesign.design.nonlinear_loop import (ELEMENTS, Element, sampled_describing_function,
                                            sequence_describing_function,
                                            stepped_sequence_describing_function)

ELEMENT_CASES = [("saturation", {"limit": 0.7, "slope": 2.0}), ("dead-zone", {"width": 0.3}),
                 ("relay", {"level": 1.5, "hysteresis": 0.2}), ("coulomb", {"level": 0.5}),
                 ("backlash", {"width": 0.4}), ("dahl", {"gamma": 3.0, "level": 0.5})]


@settings(max_examples=30, deadline=None)
@given(st.sampled_from(ELEMENT_CASES), st.floats(0.25, 50.0))
def test_sampled_first_harmonic_is_the_closed_form(case, amplitude):
    """The element driven by a sine (memory included) against Gelb & Vander Velde's N.

    4096 samples per period: the Riemann sum of a continuous output with kinks
    (saturation, dead zone, backlash) errs by ~(2 pi/4096)^2 = 2.4e-6 of its
    scale; a relay's jump lands between samples, an error of ~2 pi/4096 of its
    level (2e-3 relative with the 4/pi factor).
    """
    kind, params = case
    element = Element(kind, params)
    sampled = complex(sampled_describing_function(element, [amplitude])[0])
    closed = complex(ELEMENTS[kind][0](amplitude, **params))
    jumps = kind in ("relay", "coulomb")
    scale = max(abs(closed), 4 * params.get("level", 1.0) / (np.pi * amplitude))
    assert abs(sampled - closed) <= (2e-3 if jumps else 1e-5) * scale


@settings(max_examples=5, deadline=None)
@given(st.floats(0.6, 5.0))
def test_saturation_cycle_of_the_mass_spring_loop_by_hand(k_i):
    """L = k_i / (s (s^2 + 0.5 s + 1)) crosses the negative real axis at omega = 1 with
    L = -2 k_i, whatever k_i: the cycle is at omega = 1 and N(a) = 1/(2 k_i) (1e-9)."""
    import redesign

    A = [[0, k_i, 0], [0, 0, 1], [0, -1, -0.5]]
    result = redesign.solve("mass-spring-saturation", overrides={"model.A": A})
    assert result.status == "optimal", result.message
    assert result.gains["omega"] == pytest.approx(1.0, rel=1e-9)
    N = float(describing.saturation(result.gains["amplitude"], 1.0))
    assert N == pytest.approx(1 / (2 * k_i), rel=1e-9)
    assert result.gains["stable"] is True


def test_mass_spring_cycle_is_the_simulated_one(run_cli):
    code, out, _ = run_cli("solve", "mass-spring-saturation", "--json")
    r = json.loads(out)
    assert code == 0 and r["status"] == "optimal"
    row = dict(zip(r["tables"]["simulation"]["columns"], r["tables"]["simulation"]["rows"][0]))
    # the describing function's error for this third-order low-pass loop: about 1 %
    assert row["ending"] == "sustained"
    assert abs(row["fundamental_error_pct"]) < 2 and abs(row["omega_error_pct"]) < 2


def test_an_unstable_threshold_is_reported_and_simulated(run_cli):
    """Dead zone: N rises with a, so the cycle is unstable (Loeb), and inside it the loop settles."""
    code, out, _ = run_cli("solve", "mass-spring-saturation", "--set",
                           'design.nonlinearity={type = "dead-zone", width = 0.5}', "--json")
    r = json.loads(out)
    assert code == 0 and r["status"] == "optimal" and r["gains"]["stable"] is False
    assert float(describing.dead_zone(r["gains"]["amplitude"], 0.5)) == pytest.approx(0.5,
                                                                                      rel=1e-9)
    assert r["tables"]["simulation"]["rows"][0][1] == "decays"


@pytest.mark.parametrize("override, message", [
    ('design.nonlinearity={type = "hinge"}', "design.nonlinearity.type"),
    ('design.nonlinearity={type = "saturation", width = 1}', "design.nonlinearity.width: unknown key"),
    ('design.nonlinearity={type = "saturation", limit = -1}', "design.nonlinearity.limit"),
    ('design.nonlinearity={type = "relay", hysteresis = 0.5}', "design.box.amplitude[0]"),
    ("model.dt=0.1", "model.dt"),
    ('design.output="speed"', "design.output"),
])
def test_bad_loops_are_input_errors(run_cli, override, message):
    argv = ["solve", "mass-spring-saturation", "--set", override]
    if "hysteresis" in override:
        argv += ["--set", "design.box={amplitude = [0.1, 10]}"]
    code, _, err = run_cli(*argv)
    assert code == 2 and message in err and len(err.splitlines()) == 1, err


def test_every_cycle_is_exported_as_a_case(run_cli):
    """Each solution of the table becomes a case of the CSV export, with its gains."""
    import csv
    import io

    code, out, _ = run_cli("export", "mass-spring-saturation", "--format", "csv")
    rows = list(csv.DictReader(io.StringIO(out)))
    cases = {r["case"] for r in rows if r["case"]}
    assert code == 0 and cases == {"solution 0 (stable)"}
    amplitude = [float(r["value"]) for r in rows if r["case"] and r["gain"] == "amplitude"]
    assert amplitude == pytest.approx([2.4754144724670], rel=1e-12)


@settings(max_examples=40, deadline=None)
@given(st.sampled_from(ELEMENT_CASES), st.integers(3, 40), st.floats(-np.pi, np.pi),
       st.floats(0.05, 20.0))
def test_steady_sequence_is_the_stepped_element(case, n, phi, amplitude):
    """N(a, phi, n) from the vectorised steady sequence against the scalar element
    stepped from rest until its output repeats (1e-12 relative: both are exact; the
    Dahl law's stepped loop converges geometrically to 1e-14)."""
    kind, params = case
    fast = complex(sequence_describing_function(Element(kind, params), [amplitude], phi, n)[0])
    slow = stepped_sequence_describing_function(Element(kind, params), amplitude, phi, n)
    assert abs(fast - slow) <= 1e-12 * max(abs(slow), 1.0)


def test_lst_friction_loop_as_a_users_plant_with_the_dahl_element():
    """The LST loop of chapter 7 written as a state-space plant with the library's Dahl
    element gives lst-limit-cycle's solutions (1e-9), and its held-input simulation
    reaches the stable cycle that the LST's own event-driven simulation reaches (1 %)."""
    import control

    import redesign
    from redesign.models import lst
    from conftest import solved

    problem, reference = solved("lst-limit-cycle")
    params = problem.model_params
    A, b, c = lst.friction_loop(params, problem.design["G"])
    users = redesign.Problem(
        kind="limit-cycle", plant=control.ss(A, b[:, None], c[None, :], 0),
        design={"nonlinearity": {"type": "dahl", "gamma": problem.design["gamma"],
                                 "level": params["t_gfo"]},
                "box": problem.design["box"], "simulate": {"tolerance": 0.6}})
    result = redesign.solve(users)
    assert result.status == "optimal", result.message
    ours = np.array(result.tables["solutions"]["rows"])[:, :2].astype(float)
    theirs = np.array(reference.tables["solutions"]["rows"])[:, :2].astype(float)
    assert ours == pytest.approx(theirs, rel=1e-9)
    sim = dict(zip(result.tables["simulation"]["columns"], result.tables["simulation"]["rows"][0]))
    lst_sim = [dict(zip(reference.tables["simulation"]["columns"], row))
               for row in reference.tables["simulation"]["rows"]]
    lst_sim = next(r for r in lst_sim if r["ending"] == "sustained")
    assert sim["ending"] == "sustained"
    assert sim["omega_sim"] == pytest.approx(lst_sim["omega_sim"], rel=0.01)
    assert sim["fundamental_sim"] == pytest.approx(lst_sim["fundamental_sim"], rel=0.01)


def test_sampled_cycle_tends_to_the_continuous_one():
    """As the samples per period grow, the sampled loop's cycle tends to the continuous
    loop's (omega = 1 rad/s, a = 2.4754): the error shrinks and is below 1 % at n = 400."""
    import redesign

    result = redesign.solve("mass-spring-sampled-saturation",
                            {"design.n": [25, 100, 400], "design.box.T": [0.005, 1.0]})
    assert result.status == "optimal", result.message
    rows = {row[0]: row for row in result.tables["solutions"]["rows"]}
    errors = [max(abs(rows[n][4] - 1.0), abs(rows[n][3] / 2.4754144724670 - 1)) for n in
              (25, 100, 400)]
    assert errors[0] > errors[1] > errors[2] and errors[2] < 0.01


@pytest.mark.parametrize("override, message", [
    ("model.D=[[0.1]]", "model.D: the sampled loop needs no feedthrough"),
    ("model.dt=0.1", "design.box.T: the plant is sampled (model.dt): its period is fixed"),
    ("design.n=2", "design.n: must be >= 3"),
    ("design.initial=[1.0, 2.0]", "design.initial needs one order n"),
    ("design.n=[4, 4]", "design.n: orders repeat"),
    ('design.nonlinearity={type = "relay", hysteresis = 0.1}', "hysteresis: a relay with"),
])
def test_bad_sampled_loops_are_input_errors(run_cli, override, message):
    code, _, err = run_cli("solve", "mass-spring-sampled-saturation", "--set", override)
    assert code == 2 and message in err, err


def test_a_failed_cross_check_fails_the_sampled_loop(run_cli, monkeypatch):
    from redesign.design import nonlinear_loop

    code, out, _ = run_cli("solve", "mass-spring-sampled-saturation")
    assert code == 0 and out.startswith("mass-spring-sampled-saturation: optimal")
    monkeypatch.setattr(nonlinear_loop, "stepped_sequence_describing_function",
                        lambda *a, **k: 0.0)
    code, out, _ = run_cli("solve", "mass-spring-sampled-saturation")
    assert code == 1 and out.startswith("mass-spring-sampled-saturation: failed")


def _sampled_mass_spring(T, **design):
    """The mass-spring loop of mass-spring-sampled-saturation, discretised by control.c2d."""
    import control

    A = np.array([[0, 1, 0], [0, 0, 1], [0, -1, -0.5]])
    B = np.array([[0], [0], [1.0]])
    d = control.c2d(control.ss(A, B, [[1, 0, 0]], 0), T, "zoh")
    return {"name": "ms-dt", "title": "mass-spring, sampled", "kind": "limit-cycle-discrete",
            "model": {"name": "state-space", "A": np.asarray(d.A).tolist(),
                      "B": np.asarray(d.B).tolist(), "C": [[1, 0, 0]], "dt": T},
            "design": {"nonlinearity": {"type": "saturation", "limit": 1.0}, "n": [4],
                       **design}}


def test_plant_with_dt_has_the_phases_and_amplitudes_derived_by_hand():
    """dt plant at the n = 4 period T = 2.0201896 s of mass-spring-sampled-saturation:
    the (phi, a) scan finds exactly two period-4T oscillations. phi = 0: N = 1/a and
    a = -L(T, j) = 2.0607792, that problem's own reference. phi = 45 deg: the samples
    (a/sqrt 2)[1, -1, -1, 1] all saturate, N = sqrt(2)/a, a = -sqrt(2) L(T, j). Both to
    1e-9 (the references' brentq tolerance); the degree check passes."""
    import redesign

    T, a4 = 2.0201895990109313, 2.0607791796010106
    result = redesign.solve(_sampled_mass_spring(T))
    assert result.status == "optimal", result.message
    rows = [dict(zip(result.tables["solutions"]["columns"], r))
            for r in result.tables["solutions"]["rows"]]
    assert [round(r["phi_deg"], 6) for r in rows] == [0.0, 45.0]
    assert rows[0]["amplitude"] == pytest.approx(a4, abs=1e-9)
    assert rows[1]["amplitude"] == pytest.approx(np.sqrt(2) * a4, abs=1e-9)
    assert all(r["T"] == T for r in rows)
    # a Newton start near the second one reaches it
    start = redesign.solve(_sampled_mass_spring(T, initial=[50.0, 3.0]))
    assert start.gains["phi_deg"] == pytest.approx(45.0, abs=1e-6)


def test_plant_with_dt_refuses_a_given_phase(run_cli, tmp_path):
    """With dt the sample phase is an unknown: design.phi_deg is refused (exit 2)."""
    import tomli_w

    path = tmp_path / "ms-dt.toml"
    path.write_text(tomli_w.dumps(_sampled_mass_spring(1.0, phi_deg=10.0)))
    code, _, err = run_cli("solve", str(path))
    assert code == 2 and "design.phi_deg: the plant is sampled" in err, err


def test_sampled_response_cache_is_the_direct_evaluation():
    """The cached response of a scan's long arrays of T is the uncached one, and
    reading or changing a returned array leaves the cache as it was."""
    from redesign.analysis.sampling import SampledResponse, response_at, sampled_plant

    A = np.array([[0.0, 1.0], [-2.0, -0.3]])
    b, c = np.array([0.0, 1.0]), np.array([1.0, 0.0])
    calls = []
    matrices = sampled_plant(A, b)
    loop = SampledResponse(lambda T: (calls.append(len(T)), matrices(T))[1], c)
    T = np.geomspace(0.01, 2.0, 3 * SampledResponse.WHOLE)
    direct = {}
    for n in (3, 4):
        Phi, g = matrices(T)
        direct[n] = response_at(Phi, g, c, np.full(len(T), np.exp(2j * np.pi / n)))
    first = loop.response(3)(T)
    first[:] = 0.0  # the caller's copy only
    assert np.array_equal(loop.response(3)(T), direct[3])
    assert np.array_equal(loop.response(4)(T), direct[4])
    assert calls == [len(T)]  # the matrices of the array once, for both n
    short = T[:5]  # short arrays (Newton's points) are evaluated as before
    Phi, g = matrices(short)
    assert np.allclose(loop.response(3)(short), response_at(Phi, g, c, np.full(5, np.exp(2j * np.pi / 3))),
                       rtol=1e-14, atol=0)
