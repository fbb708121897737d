"""Physics core checks against independent references.

Every reference here is written from the paper (Eshkabilov, eqs. (1)-(11), Tables 1-5) or from
first principles with numpy/scipy, never taken from the code under test:

- passive steady-state sine response vs the analytic 2-DOF frequency response of eq. (1);
- modal frequencies / damping ratios vs the eigenvalues of the analytic M, C, K matrices, and the
  kernel's own Jacobian (finite differences of ``kernel.rhs_at``) vs the analytic state matrix;
- the kernel's RK4 vs ``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-10) on the same RHS for
  every paper MR model, both damper wirings, a sine and a step road;
- ``rhs_at`` vs an independent numpy implementation of eq. (2) and the damper equations;
- the sign convention of U_c = -F_mr on a hand-made state;
- the episode energy balance e_road = Δe_stored + e_visc + e_mr, and each integral vs a
  quadrature of the recorded signals;
- seeding: same seed -> bit-identical, different seeds -> different.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import qcar_env
from qcar_env import kernel as K
from qcar_env.batch import damper_row, plant_row
from qcar_env.config import EnvConfig
from qcar_env.dampers import make_damper
from qcar_env.linear import modes
from qcar_env.params import VehicleParams, make_vehicle

# Paper Table 1 (written out here, not read from the code).
MS, MU, KS, KU, CS, CU = 2500.0, 320.0, 80000.0, 500000.0, 320.0, 15020.0
MR_MODELS = ("bingham", "dahl", "lugre", "bouc_wen")


# ---------------------------------------------------------------- independent references

def _mck(ms=MS, mu=MU, ks=KS, ku=KU, cs=CS, cu=CU):
    """Mass, damping and stiffness matrices of eq. (1), q = [z_s, z_u]."""
    m = np.diag([ms, mu])
    c = np.array([[cs, -cs], [-cs, cs + cu]])
    k = np.array([[ks, -ks], [-ks, ks + ku]])
    return m, c, k


def _transmissibility(f_hz):
    """Complex z_s / r of eq. (1) at f_hz: (K - ω²M + jωC) Z = [0, k_u + jω c_u] R."""
    m, c, k = _mck()
    w = 2.0 * math.pi * f_hz
    z = np.linalg.solve(k - w * w * m + 1j * w * c, np.array([0.0, KU + 1j * w * CU]))
    return z[0]


def _state_matrix():
    """First-order form x' = A x of eq. (1), x = [z_s, z_u, ż_s, ż_u]."""
    m, c, k = _mck()
    mi = np.linalg.inv(m)
    return np.block([[np.zeros((2, 2)), np.eye(2)], [-mi @ k, -mi @ c]])


def _modes_from(a):
    lam = np.linalg.eigvals(a)
    lam = lam[np.imag(lam) > 0]
    lam = lam[np.argsort(np.abs(lam))]
    wn = np.abs(lam)
    return wn / (2 * math.pi), -np.real(lam) / wn


def _sine(a, f):
    w = 2.0 * math.pi * f
    return lambda t: (a * math.sin(w * t), a * w * math.cos(w * t))


def _half_cosine_step(h, t0, rise):
    """The documented finite-rise step r = h (1 - cos(π (t - t0)/τ))/2 (paper section 4)."""
    def road(t):
        tau = t - t0
        if tau <= 0.0:
            return 0.0, 0.0
        if tau >= rise:
            return h, 0.0
        a = math.pi / rise
        return 0.5 * h * (1.0 - math.cos(a * tau)), 0.5 * h * a * math.sin(a * tau)
    return road


def _ref_damper(p, xd, vd, u, s0):
    """Independent damper equations, parameters read from the dataclass by name.

    Returns (F_mr, ds0/dt). Bingham: eq. (3) with sgn smoothed by tanh(v/v_eps) (documented in
    dampers/bingham.py); Dahl eqs. (4)-(5); LuGre eqs. (6)-(8) with the documented affine
    voltage law of σ0 (force side) and σ2; Bouc-Wen eqs. (9)-(11) with the velocity form β ż |y|^n.
    """
    name = p.name
    if name == "passive":
        return 0.0, 0.0
    if name == "bingham":
        return (p.fc_a + p.fc_b * u) * math.tanh(vd / p.v_eps) + p.c0 * vd + p.f0, 0.0
    if name == "dahl":
        return p.k * vd + (p.k_wa + p.k_wb * u) * s0, p.rho * (vd - abs(vd) * s0)
    if name == "lugre":
        y_ss = (p.f_c + (p.f_s - p.f_c) * math.exp(-(vd / p.v_s) ** 2)) / p.sigma0
        dy = vd - abs(vd) * s0 / y_ss
        return (p.sigma_a + p.sigma_b * u) * s0 + p.sigma1 * dy + (p.sigma2_a + p.sigma2_b * u) * vd, dy
    if name == "bouc_wen":
        dy = -p.gamma * abs(vd) * s0 * abs(s0) ** (p.n - 1.0) - p.beta * vd * abs(s0) ** p.n + p.a * vd
        return (p.c0a + p.c0b * u) * vd + p.k0 * xd + (p.alpha_a + p.alpha_b * u) * s0 + p.f0, dy
    raise AssertionError(name)


def _ref_rhs(veh, p, wiring, x, u, r, dr, fa):
    """Eq. (2) exactly as printed, with U_c = fa - F_mr (the MR force enters the sprung mass with a
    minus sign and the unsprung mass with a plus). Returns (dx/dt, F_mr)."""
    zs, zu, vs, vu, s0, _ = x
    if wiring == "sprung":
        f, ds0 = _ref_damper(p, zs, vs, u, s0)
    else:
        f, ds0 = _ref_damper(p, zs - zu, vs - vu, u, s0)
    uc = fa - f
    a_s = (-veh.c_s * (vs - vu) - veh.k_s * (zs - zu) + uc) / veh.m_s
    a_u = (-veh.c_s * (vu - vs) - veh.k_s * (zu - zs) - veh.c_u * vu - veh.k_u * zu - uc
           + veh.k_u * r + veh.c_u * dr) / veh.m_u
    return np.array([vs, vu, a_s, a_u, ds0, 0.0]), f


def _rows(vehicle=None, damper="passive", wiring="relative"):
    cfg = EnvConfig.from_dict(vehicle=vehicle if vehicle is not None else "eshkabilov", damper=damper,
                              damper_input=wiring)
    return plant_row(cfg.vehicle, cfg), damper_row(cfg.damper), cfg


# ---------------------------------------------------------------- passive frequency response

@pytest.mark.parametrize("f_hz", [0.3, 0.836, 2.1, 6.78, 15.0])
def test_passive_sine_steady_state_matches_transmissibility(f_hz):
    amp = 0.01
    # 90 s: the body mode decays as exp(-ζω t) = exp(-0.105 t), so its transient is < 1e-4 of
    # its initial size after 80 s; the fit uses the last 10 s. record="control" keeps it fast.
    tr = qcar_env.simulate(None, damper="passive", road={"kind": "sine", "amplitude": amp, "frequency": f_hz},
                           duration=90.0, record="control")
    m = tr.t >= 80.0
    w = 2.0 * math.pi * f_hz
    t = tr.t[m]
    basis = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
    (b, a, _), *_ = np.linalg.lstsq(basis, tr.z_s[m], rcond=None)
    # r = A sin(ωt) = Im(A e^{jωt}) -> z_s = Im(H A e^{jωt}) = A (Re H sin ωt + Im H cos ωt)
    h_sim = (b + 1j * a) / amp
    h_ref = _transmissibility(f_hz)
    assert abs(h_sim - h_ref) <= 0.01 * abs(h_ref), (f_hz, h_sim, h_ref)


def test_linear_transmissibility_matches_analytic():
    from qcar_env import linear

    f = np.array([0.3, 0.836, 2.1, 6.78, 15.0, 20.8])
    got = linear.transmissibility(VehicleParams(), f)
    ref = np.array([_transmissibility(fi) for fi in f])
    np.testing.assert_allclose(got, ref, rtol=1e-6)


# ---------------------------------------------------------------- modal analysis

def test_analytic_modes_are_the_published_values():
    fn, zeta = _modes_from(_state_matrix())
    np.testing.assert_allclose(fn, [0.836, 6.78], rtol=0.005)
    assert abs(zeta[0] - 0.020) < 0.001
    assert abs(zeta[1] - 0.56) < 0.005


def test_vehicle_modes():
    fn, zeta = modes(VehicleParams())
    np.testing.assert_allclose(fn, [0.836, 6.78], rtol=0.005)
    assert abs(zeta[0] - 0.020) < 0.001
    assert abs(zeta[1] - 0.56) < 0.005
    fr, zr = _modes_from(_state_matrix())
    np.testing.assert_allclose(fn, fr, rtol=1e-6)
    np.testing.assert_allclose(zeta, zr, rtol=1e-6)


def test_rhs_at_jacobian_is_the_analytic_state_matrix():
    """The kernel's own linearisation (central differences of rhs_at about rest) reproduces the
    analytic A of eq. (1) and hence its modes."""
    P, D, _ = _rows()
    eps = 1e-6
    jac = np.empty((4, 4))
    for j in range(4):
        e = np.zeros(6)
        e[j] = eps
        fp, _ = K.rhs_at(P, D, e, 0.0, 0.0, 0.0, 0.0)
        fm, _ = K.rhs_at(P, D, -e, 0.0, 0.0, 0.0, 0.0)
        jac[:, j] = ((fp - fm) / (2 * eps))[:4]
    a = _state_matrix()
    np.testing.assert_allclose(jac, a, rtol=1e-7, atol=1e-7 * np.abs(a).max())
    fn, zeta = _modes_from(jac)
    np.testing.assert_allclose(fn, [0.836, 6.78], rtol=0.005)
    np.testing.assert_allclose(zeta, _modes_from(a)[1], rtol=1e-6)


# ---------------------------------------------------------------- RK4 vs solve_ivp

def _ivp(fun, x0, breaks, t_eval):
    """solve_ivp (DOP853, rtol 1e-10) over segments split at the road's kinks; dense output."""
    out = np.empty((len(x0), t_eval.size))
    x = np.asarray(x0, dtype=float)
    for a, b in zip(breaks[:-1], breaks[1:]):
        sol = solve_ivp(fun, (a, b), x, method="DOP853", rtol=1e-10, atol=1e-13, dense_output=True)
        assert sol.success, sol.message
        m = (t_eval >= a) & (t_eval <= b)
        out[:, m] = sol.sol(t_eval[m])
        x = sol.y[:, -1]  # the state at b (no t_eval, so the last point is b itself)
    return out


ROADS = {
    "sine": ({"kind": "sine", "amplitude": 0.075, "frequency": 2.1}, _sine(0.075, 2.1), [0.0, 10.0]),
    "step": ({"kind": "step", "height": 0.075, "t0": 1.0, "rise_time": 0.01},
             _half_cosine_step(0.075, 1.0, 0.01), [0.0, 1.0, 1.01, 10.0]),
}


@pytest.mark.parametrize("wiring", ["relative", "sprung"])
@pytest.mark.parametrize("road", ["sine", "step"])
@pytest.mark.parametrize("model", MR_MODELS)
def test_mr_models_rk4_vs_solve_ivp(model, road, wiring):
    spec, road_fn, breaks = ROADS[road]
    u = 5.0
    P, D, cfg = _rows(damper=model, wiring=wiring)
    tr = qcar_env.simulate(u, config=EnvConfig.from_dict(damper=model, damper_input=wiring, road=spec),
                           duration=10.0)

    def fun(t, x):
        r, dr = road_fn(t)
        dx, _ = K.rhs_at(P, D, x, u, r, dr, 0.0)
        return dx

    ref = _ivp(fun, np.zeros(6), breaks, tr.t)
    assert np.isfinite(tr.z_s).all()
    assert np.abs(tr.z_s - ref[0]).max() < 1e-5
    assert np.abs(tr.z_u - ref[1]).max() < 1e-5
    # the car actually moved (a vacuous comparison would pass too)
    assert np.abs(tr.z_s).max() > 0.01


# ---------------------------------------------------------------- rhs_at vs independent equations

def _random_states(rng, model, n):
    x = np.zeros((n, 6))
    x[:, 0:2] = rng.uniform(-0.1, 0.1, (n, 2))
    x[:, 2:4] = rng.uniform(-1.0, 1.0, (n, 2))
    scale = {"passive": 0.0, "bingham": 0.0, "dahl": 1.0, "lugre": 0.05, "bouc_wen": 1.2}[model]
    x[:, 4] = rng.uniform(-scale, scale, n)
    # a few velocities inside the tanh/Stribeck regions and exactly zero
    x[:5, 2:4] = rng.uniform(-0.01, 0.01, (5, 2))
    x[5, 2:4] = 0.0
    return x


@pytest.mark.parametrize("wiring", ["relative", "sprung"])
@pytest.mark.parametrize("model", ("passive",) + MR_MODELS)
def test_rhs_at_matches_independent_equations(model, wiring):
    rng = np.random.default_rng(zlib.crc32(f"{model}/{wiring}".encode()))
    P, D, cfg = _rows(damper=model, wiring=wiring)
    veh, p = cfg.vehicle, cfg.damper
    for x in _random_states(rng, model, 200):
        u = rng.uniform(0.0, 5.0)
        r, dr, fa = rng.uniform(-0.05, 0.05), rng.uniform(-1.0, 1.0), rng.uniform(-500.0, 500.0)
        got, f = K.rhs_at(P, D, x, u, r, dr, fa)
        ref, fref = _ref_rhs(veh, p, wiring, x, u, r, dr, fa)
        np.testing.assert_allclose(got, ref, rtol=1e-11, atol=1e-9)
        assert f == pytest.approx(fref, rel=1e-12, abs=1e-9)


@pytest.mark.parametrize("n_exp, beta", [(1.5, 0.0), (2.0, 0.4), (3.0, -0.3)])
def test_bouc_wen_general_exponent_matches_eq9(n_exp, beta):
    """The n != 2 branch and a non-zero β (velocity form β ż |y|^n) of eq. (9)."""
    p = replace(make_damper("bouc_wen"), n=n_exp, beta=beta)
    rng = np.random.default_rng(7)
    P, _, cfg = _rows(damper="bouc_wen")
    D = damper_row(p)
    for x in _random_states(rng, "bouc_wen", 100):
        u = rng.uniform(0.0, 5.0)
        got, f = K.rhs_at(P, D, x, u, 0.01, 0.1, 0.0)
        ref, fref = _ref_rhs(cfg.vehicle, p, "relative", x, u, 0.01, 0.1, 0.0)
        np.testing.assert_allclose(got, ref, rtol=1e-11, atol=1e-9)
        assert f == pytest.approx(fref, rel=1e-12, abs=1e-9)


# ---------------------------------------------------------------- sign convention

def test_sign_convention_on_a_hand_made_state():
    """U_c = -F_mr: z_s'' = -(k_s x + c_s v + F)/m_s and z_u'' = (k_s x + c_s v + F + F_tyre)/m_u."""
    P, D, _ = _rows(damper="dahl")
    zs, zu, vs, vu, w = 0.01, -0.02, 0.3, -0.1, 0.4
    u, r, dr = 5.0, 0.005, 0.2
    x, v = zs - zu, vs - vu                      # 0.03 m, 0.4 m/s (extension)
    f_hand = 350.0 * v + (800.0 + 250.0 * u) * w  # Dahl eq. (4), Table 3: 140 + 820 = 960 N
    tyre = KU * (r - zu) + CU * (dr - vu)        # 12 500 + 4 506 = 17 006 N
    dx, f = K.rhs_at(P, D, np.array([zs, zu, vs, vu, w, 0.0]), u, r, dr, 0.0)
    assert f == pytest.approx(960.0, rel=1e-12)
    assert f == pytest.approx(f_hand, rel=1e-12)
    assert dx[2] == pytest.approx(-(KS * x + CS * v + f_hand) / MS, rel=1e-12)   # -1.3952 m/s^2
    assert dx[3] == pytest.approx((KS * x + CS * v + f_hand + tyre) / MU, rel=1e-12)
    assert dx[2] == pytest.approx(-1.3952, rel=1e-12)
    assert dx[3] == pytest.approx(20494.0 / 320.0, rel=1e-12)
    # dw/dt = ρ (v - |v| w)
    assert dx[4] == pytest.approx(25.0 * (v - abs(v) * w), rel=1e-12)
    # the resisting force on extension pulls the body down and the wheel up, relative to passive
    Pp, Dp, _ = _rows(damper="passive")
    dp, fp = K.rhs_at(Pp, Dp, np.array([zs, zu, vs, vu, 0.0, 0.0]), u, r, dr, 0.0)
    assert fp == 0.0
    assert dx[2] - dp[2] == pytest.approx(-f_hand / MS, rel=1e-9)
    assert dx[3] - dp[3] == pytest.approx(+f_hand / MU, rel=1e-9)
    # an actuator force fa = F_mr in U_c = fa - F_mr cancels the damper exactly
    dc, _ = K.rhs_at(P, D, np.array([zs, zu, vs, vu, w, 0.0]), u, r, dr, f_hand)
    assert dc[2] == pytest.approx(dp[2], rel=1e-12)
    assert dc[3] == pytest.approx(dp[3], rel=1e-12)


# ---------------------------------------------------------------- energy balance

def _trapz(y, t):
    return np.concatenate([[0.0], np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(t))])


@pytest.mark.parametrize("road", [{"kind": "sine", "amplitude": 0.075, "frequency": 2.1},
                                  {"kind": "white_noise", "seed": 11}], ids=["sine", "noise"])
@pytest.mark.parametrize("model, wiring", [("passive", "relative")] + [(m, w) for m in MR_MODELS
                                                                        for w in ("relative", "sprung")])
def test_energy_balance(model, wiring, road):
    # e_mr is the work done on the damper, F (ż_s - ż_u), whichever signal drives the model
    tr = qcar_env.simulate(5.0, damper=model, road=road, duration=10.0, damper_input=wiring)
    veh = make_vehicle(None)
    scale = np.abs(tr.e_road).max()
    assert scale > 100.0
    residual = tr.e_road - (tr.e_stored - tr.e_stored[0]) - tr.e_visc - tr.e_mr
    assert np.abs(residual).max() <= 0.01 * scale
    # each term is what it says, against the recorded signals
    x = tr.travel
    stored = 0.5 * (veh.m_s * tr.dz_s ** 2 + veh.m_u * tr.dz_u ** 2 + veh.k_s * x ** 2
                    + veh.k_u * (tr.z_u - tr.road) ** 2)
    np.testing.assert_allclose(tr.e_stored, stored, rtol=1e-9, atol=1e-9 * scale)
    np.testing.assert_allclose(tr.tyre_force, veh.k_u * (tr.road - tr.z_u) + veh.c_u * (tr.droad - tr.dz_u),
                               rtol=1e-9, atol=1e-9 * np.abs(tr.tyre_force).max())
    # Quadratures over each sample interval. The road slope over an interval is taken as
    # Δr/Δt (exact for the piecewise-linear noise road, whose recorded r' jumps at its sample
    # points; second-order for smooth roads), then the trapezoid rule in the states.
    dt = np.diff(tr.t)
    dr = np.diff(tr.road) / dt

    def interval_trapz(f):
        return np.concatenate([[0.0], np.cumsum(0.5 * (f(slice(None, -1)) + f(slice(1, None))) * dt)])

    visc = interval_trapz(lambda j: veh.c_s * tr.dtravel[j] ** 2 + veh.c_u * (dr - tr.dz_u[j]) ** 2)
    road_work = interval_trapz(lambda j: (veh.k_u * (tr.road[j] - tr.z_u[j]) + veh.c_u * (dr - tr.dz_u[j])) * dr)
    mr = _trapz(tr.force * tr.dtravel, tr.t)
    assert np.abs(tr.e_visc - visc).max() <= 0.01 * scale
    assert np.abs(tr.e_mr - mr).max() <= 0.01 * scale
    assert np.abs(tr.e_road - road_work).max() <= 0.01 * scale
    assert tr.e_visc[-1] > 0.0
    if model == "passive":
        assert np.all(tr.e_mr == 0.0)
    else:
        assert tr.e_mr[-1] > 0.0  # the MR damper dissipates over an episode


# ---------------------------------------------------------------- seeding

@pytest.mark.parametrize("road", [{"kind": "white_noise"}, {"kind": "iso8608", "class": "C"}],
                         ids=["white_noise", "iso8608"])
def test_same_seed_is_bit_identical_and_seeds_differ(road):
    kw = dict(damper="bouc_wen", road=road, duration=3.0, observation=["z_s", "dz_s", "travel"],
              obs_noise={"z_s": 1e-3})
    a = qcar_env.simulate(2.0, seed=123, **kw)
    b = qcar_env.simulate(2.0, seed=123, **kw)
    c = qcar_env.simulate(2.0, seed=124, **kw)
    assert a.road_spec == b.road_spec
    for name in K.SIGNALS:
        assert np.array_equal(a[name], b[name]), name
    assert np.array_equal(a.obs, b.obs)
    assert np.array_equal(a.reward, b.reward)
    assert a.road_spec["seed"] != c.road_spec["seed"]
    assert not np.array_equal(a.road, c.road)
    assert np.abs(a.z_s - c.z_s).max() > 1e-4
    assert not np.array_equal(a.obs, c.obs)
