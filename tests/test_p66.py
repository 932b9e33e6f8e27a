"""The P66 model (Sorensen 1970, Appendix B) against independent routes."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.integrate import quad

from redesign.errors import ParameterError
from redesign.models import p66

params_strategy = st.fixed_dictionaries({
    "tau_e": st.floats(0.01, 1.0),
    "delta_d": st.floats(0.0, 0.9),
    "tau_th": st.floats(0.0, 1.0),
    "taurod": st.floats(0.3, 5.0),
    "lag_over_taurod": st.floats(-2.0, 2.0),
    "dt": st.just(1.0) | st.floats(0.95, 2.0),
})


class TestAppendixB:
    def test_c1_c2_are_the_engine_response_integrals(self):
        # B.14: average over one cycle of the engine step response 1 - exp(-t/tau_e),
        # integrated numerically (quad error ~1e-14), not from our closed form.
        for tau_e, dd in [(0.075, 0.3), (0.3, 0.3), (0.3, 0.0), (0.5, 0.7)]:
            step = lambda t: 1.0 - np.exp(-t / tau_e)
            c1 = quad(step, 1.0 - dd, 2.0 - dd)[0]
            c2 = quad(step, 0.0, 1.0 - dd)[0]
            t = p66.loop_terms(p66.validate({"tau_e": tau_e, "delta_d": dd}))
            assert t["C1"] == pytest.approx(c1, abs=1e-12)
            assert t["C2"] == pytest.approx(c2, abs=1e-12)

    @pytest.mark.parametrize("tau_e", [1e-300, 1e-3, 0.075, 10.0, 1e2, 1e4])
    def test_c1_c2_do_not_cancel_for_any_engine(self, tau_e):
        # B.14's printed differences, evaluated in 60 digits (where they do not
        # cancel), against the float64 terms: 2e-16 absolute over the whole valid range
        # of tau_e. The printed form in float64 is off by ~tau_e * 1e-16 (1e-12 at
        # tau_e = 1e4 s); C1, C2 tend to 0 as the engine becomes slow.
        import mpmath

        t = p66.loop_terms(p66.validate({"tau_e": tau_e, "delta_d": 0.3}))
        with mpmath.workdps(60):
            te, dd = mpmath.mpf(tau_e), mpmath.mpf(0.3)
            c1 = 1 + te * (mpmath.exp(-(2 - dd) / te) - mpmath.exp(-(1 - dd) / te))
            c2 = 1 - dd + te * (mpmath.exp(-(1 - dd) / te) - 1)
        assert t["C1"] == pytest.approx(float(c1), abs=2e-16, rel=0)
        assert t["C2"] == pytest.approx(float(c2), abs=2e-16, rel=0)

    def test_matrix_is_b19(self):
        # The printed matrix of eq. (1)/(B.19), entry by entry, with dt = 1 s.
        p = p66.validate({"tau_e": 0.075, "delta_d": 0.3, "tau_th": 0.2,
                          "lag_over_taurod": 0.4133})
        t = p66.loop_terms(p)
        K1, K2, K3, C1, C2 = (t[k] for k in ("K1", "K2", "K3", "C1", "C2"))
        d = 1 + K2 + K3
        e = C2 * (1 + K2 + K3) + K1 * (K2 + 1)
        printed = np.array([[1, 0, 1, 0], [-1, 1, -C1, -C2], [0, 0, 0, 1],
                            [-d, K3, -C1 * d, -e]])
        F, G = p66.closed_loop_matrices(p)
        np.testing.assert_allclose(F, printed, rtol=0, atol=1e-15)
        np.testing.assert_allclose(G, [[0, 0], [1, -1], [0, 0], [K3, -K3]], atol=1e-15)
        assert K1 == pytest.approx(0.5) and K3 == pytest.approx(1 / 1.5)

    @settings(max_examples=200, deadline=None)
    @given(params_strategy)
    def test_characteristic_polynomial_is_det(self, values):
        values["delta_d"] = min(values["delta_d"], values["dt"])
        p = p66.validate(values)
        F, _ = p66.closed_loop_matrices(p)
        # np.poly(F) = det(zI - F) from eigenvalues: an independent route.
        np.testing.assert_allclose(p66.characteristic_polynomial(p), np.poly(F),
                                   rtol=1e-9, atol=1e-9 * max(1.0, np.abs(F).max() ** 4))

    @settings(max_examples=100, deadline=None)
    @given(params_strategy)
    def test_no_root_at_plus_one(self, values):
        # p(1) = K3 dt > 0 for every parameter set (derived in the model docstring).
        values["delta_d"] = min(values["delta_d"], values["dt"])
        p = p66.validate(values)
        c = p66.characteristic_polynomial(p)
        assert np.polyval(c, 1.0) == pytest.approx(p["dt"] / p["taurod"], rel=1e-9, abs=1e-9)

    @settings(max_examples=50, deadline=None)
    @given(st.lists(params_strategy, min_size=2, max_size=6))
    def test_vectorised_equals_scalar(self, sets):
        for s in sets:
            s["delta_d"] = min(s["delta_d"], s["dt"])
        stacked = {k: np.array([s[k] for s in sets]) for k in sets[0]}
        F, _ = p66.closed_loop_matrices(stacked)
        c = p66.characteristic_polynomial(stacked)
        for i, s in enumerate(sets):
            F_i, _ = p66.closed_loop_matrices(p66.validate(s))
            np.testing.assert_array_equal(F[i], F_i)
            np.testing.assert_array_equal(c[i], p66.characteristic_polynomial(p66.validate(s)))


@pytest.mark.parametrize("values, field, message", [
    ({"tau_e": 0.0}, "tau_e", "must be > 0"),
    ({"tau_e": -1.0}, "tau_e", "must be > 0"),
    ({"taurod": 0.0}, "taurod", "must be > 0"),
    ({"delta_d": -0.1}, "delta_d", "must be >= 0"),
    ({"delta_d": 1.5}, "delta_d", "must be <= dt"),
    ({"tau_th": float("nan")}, "tau_th", "finite"),
    ({"tau_e": 1e308}, "tau_e", "must be <= 10000 s"),
    ({"dt": 1e5, "delta_d": 0.0}, "dt", "must be <= 10000 s"),
    ({"lag_over_taurod": 1e13}, "lag_over_taurod", "must be <= 1e+12"),
    ({"dt": "1"}, "dt", "must be a number"),
    ({"tau_x": 1.0}, "tau_x", "unknown parameter"),
])
def test_invalid_parameters(values, field, message):
    with pytest.raises(ParameterError) as info:
        p66.validate(values)
    assert info.value.args[1] == field
    assert message in info.value.args[0]
