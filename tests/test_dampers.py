"""The paper's MR damper models driven by a prescribed displacement (``qcar_env.dampers.response``)
against independent references written from the paper (Eshkabilov eqs. (3)-(11), Tables 2-5):

- a scipy ``solve_ivp`` (DOP853, rtol 1e-10) of each damper-only ODE on a 2.5 Hz sine, with the
  exact x(t), ẋ(t), at 0, 2.5 and 5 V; Bingham (no state) against its closed form;
- closed-form constant-velocity ramps at 5 V whose coefficients are the paper's tables typed in
  here (so the voltage laws are checked through the compiled models, not just the dataclasses);
- positive hysteresis-loop area (dissipation) beyond the viscous part;
- input validation.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from qcar_env.dampers import (DAMPERS, BinghamParams, BoucWenParams, DahlParams, LuGreParams, make_damper,
                              response)

X_AMP, FREQ = 0.02, 2.5           # sine drive: 2 cm at 2.5 Hz (peak velocity 0.314 m/s)
W = 2.0 * math.pi * FREQ
DT = 1e-3
T_END = 2.0 / FREQ                # two cycles

# The paper's tables at its 5 V (typed in from the paper, not read from the code).
TABLE_5V = {
    "bingham": {"c0": 320.0, "f0": 10.0, "fc": 100.0},                                   # Table 2
    "dahl": {"k": 350.0, "fh": 800.0 + 250.0 * 5.0, "rho": 25.0},                       # Table 3
    "lugre": {"f_c": 10.0, "f_s": 25.0, "v_s": 0.04, "sigma0": 500.0, "sigma0_force": 500.0,
              "sigma1": 1.0e4, "sigma2": 0.6},                                          # Table 4
    "bouc_wen": {"gamma": 1.0, "beta": 0.0, "a": 1.5, "n": 2.0, "k0": 300.0, "c0": 4400.0 + 442.0 * 5.0,
                 "alpha": 10872.0 + 49616.0 * 5.0, "f0": 0.0},                          # Table 5
}


def _coeffs(name, u):
    """Model coefficients at voltage u: the paper's table at 5 V, else the documented voltage law
    of the params dataclass (the laws themselves are pinned at 5 V by test_voltage_laws)."""
    if u == 5.0:
        c = dict(TABLE_5V[name])
        if name == "bingham":
            c["v_eps"] = BinghamParams().v_eps  # the code's documented tanh smoothing of sgn
        return c
    p = make_damper(name)
    if name == "bingham":
        return {"c0": p.c0, "f0": p.f0, "fc": p.fc_a + p.fc_b * u, "v_eps": p.v_eps}
    if name == "dahl":
        return {"k": p.k, "fh": p.k_wa + p.k_wb * u, "rho": p.rho}
    if name == "lugre":
        return {"f_c": p.f_c, "f_s": p.f_s, "v_s": p.v_s, "sigma0": p.sigma0,
                "sigma0_force": p.sigma_a + p.sigma_b * u, "sigma1": p.sigma1,
                "sigma2": p.sigma2_a + p.sigma2_b * u}
    return {"gamma": p.gamma, "beta": p.beta, "a": p.a, "n": p.n, "k0": p.k0, "c0": p.c0a + p.c0b * u,
            "alpha": p.alpha_a + p.alpha_b * u, "f0": p.f0}


def _model(name, c):
    """(state derivative, force) of the damper-only equations with coefficients c."""
    if name == "dahl":                                   # eqs. (4)-(5)
        def ds(x, v, s):
            return c["rho"] * (v - abs(v) * s)

        def force(x, v, s):
            return c["k"] * v + c["fh"] * s
    elif name == "lugre":                                # eqs. (6)-(8)
        def y_ss(v):
            return (c["f_c"] + (c["f_s"] - c["f_c"]) * np.exp(-(v / c["v_s"]) ** 2)) / c["sigma0"]

        def ds(x, v, s):
            return v - np.abs(v) * s / y_ss(v)

        def force(x, v, s):
            return c["sigma0_force"] * s + c["sigma1"] * ds(x, v, s) + c["sigma2"] * v
    elif name == "bouc_wen":                             # eqs. (9)-(11), velocity form of the β term
        def ds(x, v, s):
            return (-c["gamma"] * np.abs(v) * s * np.abs(s) ** (c["n"] - 1.0)
                    - c["beta"] * v * np.abs(s) ** c["n"] + c["a"] * v)

        def force(x, v, s):
            return c["c0"] * v + c["k0"] * x + c["alpha"] * s + c["f0"]
    else:
        raise AssertionError(name)
    return ds, force


def _sine_drive():
    t = np.arange(int(round(T_END / DT)) + 1) * DT
    return t, X_AMP * np.sin(W * t), X_AMP * W * np.cos(W * t)


def _reference(name, u, t):
    """Force of the damper-only ODE driven by x = X sin(ωt), states from zero (solve_ivp)."""
    c = _coeffs(name, u)
    ds, force = _model(name, c)

    def fun(tt, s):
        return [ds(X_AMP * math.sin(W * tt), X_AMP * W * math.cos(W * tt), s[0])]

    sol = solve_ivp(fun, (0.0, t[-1]), [0.0], method="DOP853", rtol=1e-10, atol=1e-14, dense_output=True)
    assert sol.success
    s = sol.sol(t)[0]
    x, v = X_AMP * np.sin(W * t), X_AMP * W * np.cos(W * t)
    return force(x, v, s)


# ---------------------------------------------------------------- sine drive vs solve_ivp

@pytest.mark.parametrize("u", [0.0, 2.5, 5.0])
@pytest.mark.parametrize("name", ["dahl", "lugre", "bouc_wen"])
def test_response_matches_solve_ivp_on_sine(name, u):
    t, x, _ = _sine_drive()
    f = response(name, x, u, DT)
    ref = _reference(name, u, t)
    peak = np.abs(ref).max()
    assert peak > 10.0
    assert np.abs(f - ref).max() <= 0.01 * peak


@pytest.mark.parametrize("u", [0.0, 2.5, 5.0])
def test_bingham_closed_form_on_sine(u):
    t, x, v = _sine_drive()
    c = _coeffs("bingham", u)
    ref = c["fc"] * np.tanh(v / c["v_eps"]) + c["c0"] * v + c["f0"]   # eq. (3), no state
    f = response("bingham", x, u, DT)
    assert np.abs(f - ref).max() <= 0.01 * np.abs(ref).max()
    # away from the zero crossings of ẋ the smoothed sgn is the sign itself
    fast = np.abs(v) > 10 * c["v_eps"]
    np.testing.assert_allclose(f[fast], (c["fc"] * np.sign(v) + c["c0"] * v + c["f0"])[fast], rtol=1e-3)


def test_voltage_series_is_applied_sample_by_sample():
    """In the paper's models u only scales force terms, so with a voltage series the force at
    sample k is the constant-voltage force with u[k]."""
    t, x, _ = _sine_drive()
    rng = np.random.default_rng(3)
    u = rng.uniform(0.0, 5.0, t.size)
    for name in ["bingham", "dahl", "lugre", "bouc_wen"]:
        f = response(name, x, u, DT)
        f0 = response(name, x, 0.0, DT)
        f5 = response(name, x, 5.0, DT)
        np.testing.assert_allclose(f, f0 + (f5 - f0) * u / 5.0, rtol=1e-9, atol=1e-9 * np.abs(f5).max())


def test_passive_has_no_force():
    _, x, _ = _sine_drive()
    assert np.all(response("passive", x, 5.0, DT) == 0.0)


# ---------------------------------------------------------------- voltage laws

def test_voltage_laws_give_the_paper_tables_at_5V():
    b, l, d, bw = BinghamParams(), LuGreParams(), DahlParams(), BoucWenParams()
    assert b.fc_a + 5.0 * b.fc_b == pytest.approx(100.0, rel=1e-12)        # Table 2 F_c
    assert (b.c0, b.f0) == (320.0, 10.0)
    assert l.sigma_a + 5.0 * l.sigma_b == pytest.approx(500.0, rel=1e-12)  # Table 4 σ0
    assert l.sigma2_a + 5.0 * l.sigma2_b == pytest.approx(0.6, rel=1e-12)  # Table 4 σ2
    assert (l.sigma0, l.sigma1, l.f_c, l.f_s, l.v_s) == (500.0, 1.0e4, 10.0, 25.0, 0.04)
    assert d.k_wa + 5.0 * d.k_wb == pytest.approx(2050.0, rel=1e-12)       # Table 3 at v = 5 V
    assert (d.k, d.rho) == (350.0, 25.0)
    assert bw.alpha_a + 5.0 * bw.alpha_b == pytest.approx(258952.0, rel=1e-12)  # Table 5, eq. (11)
    assert bw.c0a + 5.0 * bw.c0b == pytest.approx(6610.0, rel=1e-12)
    assert (bw.gamma, bw.beta, bw.a, bw.n, bw.k0, bw.f0) == (1.0, 0.0, 1.5, 2.0, 300.0, 0.0)


def _ramp(v0=0.1, duration=1.0):
    t = np.arange(int(round(duration / DT)) + 1) * DT
    return t, v0 * t


@pytest.mark.parametrize("name", ["bingham", "dahl", "lugre", "bouc_wen"])
def test_constant_velocity_ramp_closed_forms_at_5V(name):
    """x = V t from rest at 5 V; closed forms with the paper's 5 V table values:
    Bingham F = F_c tanh(V/v_eps) + c0 V + F0; Dahl w = 1 - exp(-ρ x); LuGre
    y = y_ss (1 - exp(-V t/y_ss)); Bouc-Wen (β = 0, n = 2) y = sqrt(A/γ) tanh(sqrt(Aγ) x)."""
    v0 = 0.1
    t, x = _ramp(v0)
    c = TABLE_5V[name]
    if name == "bingham":
        ref = c["fc"] * math.tanh(v0 / BinghamParams().v_eps) + c["c0"] * v0 + c["f0"] + 0.0 * t
    elif name == "dahl":
        ref = c["k"] * v0 + c["fh"] * (1.0 - np.exp(-c["rho"] * x))
    elif name == "lugre":
        y_ss = (c["f_c"] + (c["f_s"] - c["f_c"]) * math.exp(-(v0 / c["v_s"]) ** 2)) / c["sigma0"]
        e = np.exp(-v0 * t / y_ss)
        ref = c["sigma0_force"] * y_ss * (1.0 - e) + c["sigma1"] * v0 * e + c["sigma2"] * v0
    else:
        y = math.sqrt(c["a"] / c["gamma"]) * np.tanh(math.sqrt(c["a"] * c["gamma"]) * x)
        ref = c["c0"] * v0 + c["k0"] * x + c["alpha"] * y + c["f0"]
    f = response(name, x, 5.0, DT)
    np.testing.assert_allclose(f, ref, rtol=1e-5, atol=1e-6 * np.abs(ref).max())


# ---------------------------------------------------------------- hysteresis

def _loop_area(f, t, v):
    """∮ F dx over the last full period (rectangle rule on a periodic integrand)."""
    n = int(round(1.0 / FREQ / DT))
    sl = slice(t.size - 1 - n, t.size - 1)
    return float(np.sum(f[sl] * v[sl]) * DT)


@pytest.mark.parametrize("u", [0.0, 5.0])
@pytest.mark.parametrize("name", ["dahl", "lugre", "bouc_wen"])
def test_hysteresis_loop_dissipates(name, u):
    t, x, v = _sine_drive()
    f = response(name, x, u, DT)
    area = _loop_area(f, t, v)
    c = _coeffs(name, u)
    c_visc = {"dahl": "k", "lugre": "sigma2", "bouc_wen": "c0"}[name]
    viscous = c[c_visc] * math.pi * X_AMP ** 2 * W       # ∮ c ẋ dx of the purely viscous term
    ref_area = _loop_area(_reference(name, u, t), t, v)
    assert area > 0.0
    assert area == pytest.approx(ref_area, rel=0.01)
    # The hysteretic element itself dissipates, by the reference's amount. (For the paper's
    # Bouc-Wen, y saturates at sqrt(A/γ) = 1.22 m, so on a 2 cm stroke y ≈ A x and its loop is
    # thin: about 0.1 J against 130 J of viscous work, but positive.) response() evaluates the
    # force with the central-difference velocity of the samples (documented), which shrinks the
    # viscous work by (ω dt)²/6; remove the viscous term with that same velocity.
    viscous_sampled = _loop_area(c[c_visc] * np.gradient(x, DT), t, v)
    assert viscous_sampled == pytest.approx(viscous, rel=1e-4)
    assert area - viscous_sampled > 0.0
    assert ref_area - viscous > 0.0
    assert area - viscous_sampled == pytest.approx(ref_area - viscous, rel=0.02)


def test_bingham_loop_area_is_coulomb_plus_viscous():
    t, x, v = _sine_drive()
    f = response("bingham", x, 5.0, DT)
    # 4 F_c X (Coulomb) + π c0 ω X² (viscous); the tanh smoothing removes a little
    expected = 4 * 100.0 * X_AMP + math.pi * 320.0 * W * X_AMP ** 2
    assert _loop_area(f, t, v) == pytest.approx(expected, rel=0.02)


# ---------------------------------------------------------------- validation

@pytest.mark.parametrize("kwargs", [
    dict(displacement=[], voltage=1.0, dt=1e-3),
    dict(displacement=np.zeros((3, 2)), voltage=1.0, dt=1e-3),
    dict(displacement=[0.0, np.nan, 0.0], voltage=1.0, dt=1e-3),
    dict(displacement=[0.0, np.inf, 0.0], voltage=1.0, dt=1e-3),
    dict(displacement=[0.0, 0.01, 0.0], voltage=np.nan, dt=1e-3),
    dict(displacement=[0.0, 0.01, 0.0], voltage=[1.0, np.inf, 1.0], dt=1e-3),
    dict(displacement=[0.0, 0.01, 0.0], voltage=[1.0, 2.0], dt=1e-3),
    dict(displacement=[0.0, 0.01, 0.0], voltage=1.0, dt=0.0),
    dict(displacement=[0.0, 0.01, 0.0], voltage=1.0, dt=-1e-3),
    dict(displacement=[0.0, 0.01, 0.0], voltage=1.0, dt=float("nan")),
    dict(displacement=[0.0, 0.01, 0.0], voltage=1.0, dt=float("inf")),
    dict(displacement=[0.0, 0.01, 0.0], voltage=1.0, dt=1e-3, substeps=0),
])
@pytest.mark.parametrize("name", ["bouc_wen", "spencer"])
def test_bad_inputs_raise_value_error(name, kwargs):
    with pytest.raises(ValueError):
        response(name, **kwargs)


def test_unknown_damper_lists_valid_names():
    with pytest.raises(ValueError) as err:
        response("magic", [0.0, 0.01], 1.0, 1e-3)
    msg = str(err.value)
    assert "magic" in msg
    for name in DAMPERS:
        assert name in msg
    for name in ["passive", "bingham", "dahl", "lugre", "bouc_wen", "spencer"]:
        assert name in msg


def test_bad_damper_mapping_raises_value_error():
    with pytest.raises(ValueError, match="valid keys"):
        response({"model": "dahl", "not_a_param": 1.0}, [0.0, 0.01], 1.0, 1e-3)
    with pytest.raises(ValueError, match="model"):
        response({"rho": 25.0}, [0.0, 0.01], 1.0, 1e-3)
    with pytest.raises(ValueError):
        response(42, [0.0, 0.01], 1.0, 1e-3)
