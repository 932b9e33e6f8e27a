"""A user's linear part with a library element: harmonic balance against independent routes."""

import json

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from redesign.analysis import describing
from redesign.design.nonlinear_loop import ELEMENTS, Element, sampled_describing_function

ELEMENT_CASES = [("saturation", {"limit": 0.7, "slope": 2.0}), ("dead-zone", {"width": 0.3}),
                 ("relay", {"level": 1.5, "hysteresis": 0.2}), ("coulomb", {"level": 0.5}),
                 ("backlash", {"width": 0.4})]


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
