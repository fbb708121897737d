"""The realistic extensions: Spencer's modified Bouc-Wen damper, the current-driver lag,
and the passenger-car preset with tyre lift-off and bump stops, against independent references:

- Spencer et al. 1997 eqs. (5)-(7) written here and solved by scipy Radau (stiff) for the
  prescribed 2.5 Hz / 1.5 cm test, and the quarter car with Spencer's damper solved by Radau;
- the lag's closed form 2 (1 - exp(-η t));
- the passenger car with lift-off and end stops written here and solved by DOP853;
- energy bookkeeping with lift-off and end stops;
- step-size convergence of the stiff Spencer model inside the car.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import qcar_env
from qcar_env import kernel as K
from qcar_env.batch import damper_row, plant_row
from qcar_env.config import EnvConfig
from qcar_env.dampers import SpencerParams, response
from qcar_env.env import QuarterCarMREnv
from qcar_env.linear import modes
from qcar_env.params import make_vehicle

# Spencer, Dyke, Sain & Carlson 1997, J. Eng. Mech. 123(3):230-238, Table 1, converted to SI
# (typed in here from the paper's units: c0a 21.0 N s/cm, c0b 3.50 N s/cm/V, k0 46.9 N/cm,
# c1a 283 N s/cm, c1b 2.95 N s/cm/V, k1 5.00 N/cm, x0 14.3 cm, αa 140 N/cm, αb 695 N/cm/V,
# γ = β = 363 cm^-2, A 301, n 2, η 190 1/s).
SP = dict(c0a=2100.0, c0b=350.0, k0=4690.0, c1a=28300.0, c1b=295.0, k1=500.0, x0=0.143,
          alpha_a=14000.0, alpha_b=69500.0, gamma=3.63e6, beta=3.63e6, a=301.0, n=2.0)
X_AMP, FREQ = 0.015, 2.5          # Spencer's test: 1.5 cm amplitude, 2.5 Hz sine
W = 2.0 * math.pi * FREQ
DT = 1e-3

# Passenger preset as documented in params.py (typed in here).
PAX = dict(m_s=400.0, m_u=50.0, k_s=20000.0, k_t=250000.0, c_s=1500.0, travel=0.08, k_stop=200000.0, g=9.81,
           c_s_semi_active=0.0)  # the MR damper replaces the 1500 N s/m passive damper


def _spencer_coeffs(u):
    return (SP["alpha_a"] + SP["alpha_b"] * u, SP["c0a"] + SP["c0b"] * u, SP["c1a"] + SP["c1b"] * u)


def _spencer_dz(q, z):
    """Spencer eq. (6): ż = -γ |q| z |z|^(n-1) - β q |z|^n + A q, q = ẋ - ẏ."""
    n = SP["n"]
    return -SP["gamma"] * abs(q) * z * abs(z) ** (n - 1.0) - SP["beta"] * q * abs(z) ** n + SP["a"] * q


def _spencer_reference(u, t):
    """Force of Spencer eqs. (5)-(7) with the prescribed x = X sin(ωt), y = z = 0 at t = 0,
    solved by Radau (rtol 1e-10). Returns F = c1 ẏ + k1 (x - x0) (eq. (5), with the preload)."""
    alpha, c0, c1 = _spencer_coeffs(u)
    k0 = SP["k0"]

    def fun(tt, s):
        y, z = s
        x, dx = X_AMP * math.sin(W * tt), X_AMP * W * math.cos(W * tt)
        dy = (alpha * z + c0 * dx + k0 * (x - y)) / (c0 + c1)          # eq. (7)
        return [dy, _spencer_dz(dx - dy, z)]

    sol = solve_ivp(fun, (0.0, t[-1]), [0.0, 0.0], method="Radau", rtol=1e-10, atol=1e-14, dense_output=True)
    assert sol.success, sol.message
    y, z = sol.sol(t)
    x, dx = X_AMP * np.sin(W * t), X_AMP * W * np.cos(W * t)
    dy = (alpha * z + c0 * dx + k0 * (x - y)) / (c0 + c1)
    return c1 * dy + SP["k1"] * (x - SP["x0"]), z


def _spencer_drive(cycles=3):
    t = np.arange(int(round(cycles / FREQ / DT)) + 1) * DT
    return t, X_AMP * np.sin(W * t)


# ---------------------------------------------------------------- Spencer damper alone

@pytest.mark.parametrize("u", [0.0, 1.0, 2.25])
def test_spencer_response_matches_radau(u):
    t, x = _spencer_drive()
    ref, z_ref = _spencer_reference(u, t)
    # The code drops the constant accumulator preload -k1 x0 (absorbed in the static
    # equilibrium, documented in dampers/spencer.py): compare with it added back.
    ref = ref + SP["k1"] * SP["x0"]
    f = response("spencer", x, u, DT)
    after_first = t >= 1.0 / FREQ
    peak = np.abs(ref[after_first]).max()
    assert np.abs(f - ref)[after_first].max() <= 0.03 * peak
    # the evolutionary variable saturates at z_ss = sqrt(A/(γ+β)) = 6.44 mm
    assert np.abs(z_ref).max() == pytest.approx(math.sqrt(SP["a"] / (SP["gamma"] + SP["beta"])), rel=1e-3)
    assert SpencerParams().z_ss == pytest.approx(6.44e-3, rel=1e-3)


def test_spencer_params_are_table_1():
    p = SpencerParams()
    for key in ("c0a", "c0b", "k0", "c1a", "c1b", "k1", "alpha_a", "alpha_b", "gamma", "beta", "a", "n"):
        assert getattr(p, key) == pytest.approx(SP[key], rel=1e-12), key
    assert p.v_max == 2.25


@pytest.mark.parametrize("u, lo, hi", [(0.0, 500.0, 700.0), (1.0, 1000.0, 1200.0), (2.25, 1400.0, 1800.0)])
def test_spencer_force_levels(u, lo, hi):
    """Peak force of the 2.5 Hz, 1.5 cm loop.

    Published range: Spencer et al. 1997 (J. Eng. Mech. 123(3)) show this test (their Fig. 6 and
    the experimental loops it is fitted to) with roughly ±0.5-0.7 kN at 0 V and ±1.4-1.8 kN at
    2.25 V, ~1.0-1.2 kN at 1 V. These bands are recalled from the figures (not re-digitised
    here). Independently, the post-yield estimate at
    the peak velocity (x = 0, z = z_ss, k0 (x - y) neglected) is
    F ≈ c1 α z_ss / (c0 + c1) + c0 c1 / (c0 + c1) X ω.
    """
    t, x = _spencer_drive()
    f = response("spencer", x, u, DT)
    last = t >= 2.0 / FREQ
    peak = max(f[last].max(), -f[last].min())
    assert lo <= peak <= hi
    alpha, c0, c1 = _spencer_coeffs(u)
    z_ss = math.sqrt(SP["a"] / (SP["gamma"] + SP["beta"]))
    estimate = c1 * alpha * z_ss / (c0 + c1) + c0 * c1 / (c0 + c1) * X_AMP * W
    assert peak == pytest.approx(estimate, rel=0.03)
    # the loop is monotone in voltage and symmetric (the preload is removed)
    assert f[last].max() == pytest.approx(-f[last].min(), rel=0.02)


def test_spencer_loop_dissipates_and_grows_with_voltage():
    t, x = _spencer_drive()
    v = X_AMP * W * np.cos(W * t)
    n = int(round(1.0 / FREQ / DT))
    sl = slice(t.size - 1 - n, t.size - 1)
    areas = [float(np.sum(response("spencer", x, u, DT)[sl] * v[sl]) * DT) for u in (0.0, 1.0, 2.25)]
    assert 0.0 < areas[0] < areas[1] < areas[2]


# ---------------------------------------------------------------- current-driver lag

def test_voltage_lag_step_response_in_simulate():
    eta = 190.0
    tr = qcar_env.simulate(2.0, vehicle="passenger", damper="spencer", road="flat", voltage_lag=eta, duration=0.5)
    np.testing.assert_allclose(tr.voltage, 2.0 * (1.0 - np.exp(-eta * tr.t)), rtol=0, atol=1e-9)
    assert np.all(tr.voltage_cmd[1:] == 2.0)
    # without lag the voltage is applied at once
    tr0 = qcar_env.simulate(2.0, vehicle="passenger", damper="spencer", road="flat", duration=0.1)
    assert np.all(tr0.voltage[1:] == 2.0)


def test_voltage_lag_step_response_in_env_info():
    eta = 190.0
    env = QuarterCarMREnv(vehicle="passenger", damper="spencer", road="flat", voltage_lag=eta,
                          info_keys=["t", "voltage"])
    _, info = env.reset(seed=0)
    assert info["voltage"] == 0.0
    for _ in range(50):
        _, _, _, _, info = env.step(np.array([2.0], dtype=np.float32))
        assert info["voltage"] == pytest.approx(2.0 * (1.0 - math.exp(-eta * info["t"])), abs=1e-9)
    assert info["t"] == pytest.approx(0.5)


# ---------------------------------------------------------------- passenger car: lift-off, stops

def _pax_reference(road_fn, breaks, t_eval, stops=True, lift_off=True):
    """Passive passenger quarter car written here: tyre force k_t (r - z_u) clipped at the static
    load -(m_s + m_u) g (the tyre cannot pull), end-stop springs k_stop beyond ±travel."""
    ms, mu, ks, kt, cs = PAX["m_s"], PAX["m_u"], PAX["k_s"], PAX["k_t"], PAX["c_s"]
    load = (ms + mu) * PAX["g"]

    def fun(t, s):
        zs, zu, vs, vu = s
        r, _ = road_fn(t)
        x = zs - zu
        fs = ks * x + cs * (vs - vu)
        if stops and abs(x) > PAX["travel"]:
            fs += PAX["k_stop"] * (x - math.copysign(PAX["travel"], x))
        ft = kt * (r - zu)
        if lift_off:
            ft = max(ft, -load)
        return [vs, vu, -fs / ms, (fs + ft) / mu]

    out = np.empty((4, t_eval.size))
    y = np.zeros(4)
    for a, b in zip(breaks[:-1], breaks[1:]):
        sol = solve_ivp(fun, (a, b), y, method="DOP853", rtol=1e-10, atol=1e-12, max_step=1e-3, dense_output=True)
        assert sol.success
        m = (t_eval >= a) & (t_eval <= b)
        out[:, m] = sol.sol(t_eval[m])
        y = sol.y[:, -1]
    return out


def _haversine(h, length, speed, position):
    def road(t):
        s = speed * t - position
        if s <= 0.0 or s >= length:
            return 0.0, 0.0
        k = 2.0 * math.pi / length
        return 0.5 * h * (1.0 - math.cos(k * s)), 0.5 * h * k * speed * math.sin(k * s)
    return road


BIG_BUMP = {"kind": "bump", "height": 0.15, "length": 0.5, "speed": 15.0, "position": 2.0}


def test_passenger_preset_is_documented():
    v = make_vehicle("passenger")
    assert (v.m_s, v.m_u, v.k_s, v.k_u, v.c_s, v.c_u) == (PAX["m_s"], PAX["m_u"], PAX["k_s"], PAX["k_t"], PAX["c_s"], 0.0)
    assert v.tyre_lift_off and v.bump_stop_travel == PAX["travel"] and v.bump_stop_stiffness == PAX["k_stop"]
    assert v.c_s_semi_active == PAX["c_s_semi_active"]
    fn, zeta = modes(v)
    np.testing.assert_allclose(fn, [1.08, 11.6], rtol=0.02)   # params.py: body 1.08 Hz, wheel hop 11.6 Hz


def test_passenger_rhs_matches_independent_equations():
    """rhs_at at random states, including travel beyond the stops and tyre extension beyond lift-off."""
    cfg = EnvConfig.from_dict(vehicle="passenger", damper="passive")
    P, D = plant_row(cfg.vehicle, cfg), damper_row(cfg.damper)
    ms, mu, ks, kt, cs = PAX["m_s"], PAX["m_u"], PAX["k_s"], PAX["k_t"], PAX["c_s"]
    load = (ms + mu) * PAX["g"]
    rng = np.random.default_rng(5)
    n_stop = n_lift = 0
    for _ in range(500):
        x = np.zeros(6)
        x[:2] = rng.uniform(-0.15, 0.15, 2)
        x[2:4] = rng.uniform(-2.0, 2.0, 2)
        r, dr = rng.uniform(-0.05, 0.05), rng.uniform(-2.0, 2.0)
        dx, f = K.rhs_at(P, D, x, 0.0, r, dr, 0.0)
        trav = x[0] - x[1]
        fs = ks * trav + cs * (x[2] - x[3])
        if abs(trav) > PAX["travel"]:
            fs += PAX["k_stop"] * (abs(trav) - PAX["travel"]) * math.copysign(1.0, trav)
            n_stop += 1
        ft = kt * (r - x[1])
        if ft < -load:
            ft = -load
            n_lift += 1
        assert f == 0.0
        np.testing.assert_allclose(dx[:4], [x[2], x[3], -fs / ms, (fs + ft) / mu], rtol=1e-11, atol=1e-9)
    assert n_stop > 50 and n_lift > 50


def test_lift_off_and_stops_match_independent_solution():
    tr = qcar_env.simulate(0.0, vehicle="passenger", damper="passive", road=BIG_BUMP, duration=3.0)
    road = _haversine(0.15, 0.5, 15.0, 2.0)
    ref = _pax_reference(road, [0.0, 2.0 / 15.0, 2.5 / 15.0, 3.0], tr.t)
    assert np.abs(tr.z_s - ref[0]).max() < 1e-4
    assert np.abs(tr.z_u - ref[1]).max() < 1e-4
    assert np.abs(tr.travel).max() > PAX["travel"]        # the stops were reached
    assert (tr.contact_force <= 0.0).any()                # and the wheel left the road


def test_tyre_lift_off_on_a_large_bump():
    load = (PAX["m_s"] + PAX["m_u"]) * PAX["g"]
    bump = {"kind": "bump", "height": 0.15, "length": 0.5, "speed": 15}
    tr = qcar_env.simulate(0.0, vehicle="passenger", damper="passive", road=bump, duration=3.0)
    # a tyre cannot pull the road: W + max(k_t (r - z_u), -W) >= 0 exactly in IEEE arithmetic
    assert tr.contact_force.min() >= 0.0
    assert tr.contact_force.min() <= 1e-9 * load           # ... but it does leave it
    airborne = tr.contact_force <= 1e-9 * load
    assert 0.001 < airborne.mean() < 0.5
    # in flight the wheel feels only the suspension and gravity: m_u z_u'' = f_susp - (m_s + m_u) g
    x, v = tr.travel[airborne], tr.dtravel[airborne]
    excess = np.maximum(np.abs(x) - PAX["travel"], 0.0) * np.sign(x)
    f_susp = PAX["k_s"] * x + PAX["c_s"] * v + PAX["k_stop"] * excess
    np.testing.assert_allclose(PAX["m_u"] * tr.ddz_u[airborne], f_susp - load, rtol=1e-9, atol=1e-6 * load)
    # the same through the env's info dict
    env = QuarterCarMREnv(vehicle="passenger", damper="passive", road=bump,
                          info_keys=["contact_force", "tyre_lift_off"])
    _, info = env.reset(seed=0)
    flags, contact = [info["tyre_lift_off"]], [info["contact_force"]]
    for _ in range(300):
        _, _, term, _, info = env.step(np.array([0.0], dtype=np.float32))
        assert not term
        flags.append(info["tyre_lift_off"])
        contact.append(info["contact_force"])
    assert any(flags) and not flags[0]
    assert min(contact) >= 0.0
    # without lift-off the same bump would demand a pulling tyre
    stuck = qcar_env.simulate(0.0, vehicle={"preset": "passenger", "tyre_lift_off": False}, damper="passive",
                              road=bump, duration=3.0)
    assert stuck.contact_force.min() < -0.1 * load


# A big speed hump / pothole: 15 cm over 3.7 m at 5 m/s (18 km/h).
BIG_OBSTACLES = [{"kind": "bump", "height": 0.15, "length": 3.7, "speed": 5.0, "position": 2.0},
                 {"kind": "pothole", "height": 0.15, "length": 3.7, "speed": 5.0, "position": 2.0}]
# Documented margin: a linear end stop of k_stop = 10 k_s arrests a relative velocity v_rel over
# about v_rel sqrt(m_eff / k_stop), m_eff = m_s m_u/(m_s + m_u) = 44 kg, i.e. ~10 mm for the
# ~0.7 m/s at which these obstacles reach the stops, and the road keeps pushing meanwhile:
# allow 20 mm (25 % of the 80 mm free travel).
STOP_MARGIN = 0.02


@pytest.mark.parametrize("road", BIG_OBSTACLES, ids=["bump", "pothole"])
def test_bump_stops_bound_the_travel(road):
    with_stops = qcar_env.simulate(0.0, vehicle="passenger", damper="passive", road=road, duration=4.0)
    no_stops = qcar_env.simulate(0.0, vehicle={"preset": "passenger", "bump_stop_stiffness": 0}, damper="passive",
                                 road=road, duration=4.0)
    limit = PAX["travel"] + STOP_MARGIN
    assert np.abs(with_stops.travel).max() < limit
    assert np.abs(no_stops.travel).max() > limit
    assert np.abs(with_stops.travel).max() > PAX["travel"]   # the stops did engage


def _passenger_energy(tr, with_flight_potential):
    """Mechanical energy about static equilibrium (c_u = 0 for the passenger car). With lift-off
    the tyre's potential is 1/2 k_t d² only while it pushes (k_t d <= W, d = z_u - r); beyond,
    the wheel is airborne and lifting it further stores W per metre (gravity):
    W²/(2 k_t) + W (d - W/k_t)."""
    ms, mu, ks, kt = PAX["m_s"], PAX["m_u"], PAX["k_s"], PAX["k_t"]
    load = (ms + mu) * PAX["g"]
    d = tr.z_u - tr.road
    tyre = 0.5 * kt * d ** 2
    if with_flight_potential:
        tyre = np.where(kt * d <= load, tyre, load ** 2 / (2 * kt) + load * (d - load / kt))
    excess = np.maximum(np.abs(tr.travel) - PAX["travel"], 0.0)
    return 0.5 * (ms * tr.dz_s ** 2 + mu * tr.dz_u ** 2 + ks * tr.travel ** 2 + PAX["k_stop"] * excess ** 2) + tyre


def _residual(tr, stored):
    return tr.e_road - (stored - stored[0]) - tr.e_visc - tr.e_mr


@pytest.mark.parametrize("damper, volts, road", [
    ("passive", 0.0, BIG_OBSTACLES[0]),
    ("spencer", 1.0, {"kind": "bump", "height": 0.15, "length": 1.0, "speed": 10.0, "position": 2.0}),
], ids=["passive", "spencer"])
def test_energy_balance_with_bump_stops(damper, volts, road):
    """End stops engaged, tyre always in contact (lift-off off): the balance must close."""
    tr = qcar_env.simulate(volts, vehicle={"preset": "passenger", "tyre_lift_off": False}, damper=damper,
                           road=road, duration=4.0)
    assert np.abs(tr.travel).max() > PAX["travel"]
    scale = np.abs(tr.e_road).max()
    assert np.abs(_residual(tr, tr.e_stored)).max() <= 0.01 * scale
    np.testing.assert_allclose(tr.e_stored, _passenger_energy(tr, False), rtol=1e-9, atol=1e-9 * scale)


def test_energy_terms_close_with_the_flight_potential():
    """With lift-off the kernel's e_road/e_visc/e_mr are consistent with the physical energy
    (tyre potential capped by gravity in flight): the road does no work while airborne."""
    tr = qcar_env.simulate(0.0, vehicle="passenger", damper="passive", road=BIG_OBSTACLES[0], duration=4.0)
    assert (tr.contact_force <= 0.0).any()
    scale = np.abs(tr.e_road).max()
    assert np.abs(_residual(tr, _passenger_energy(tr, True))).max() <= 0.01 * scale


def test_energy_balance_with_lift_off():
    """The kernel's own e_stored must close the balance when the wheel leaves the road.

    Fails at the time of writing: kernel.plant.stored_energy keeps 1/2 k_u (z_u - r)² during flight,
    while the tyre force is clipped at -(m_s + m_u) g, so e_stored over-counts by
    1/2 k_u (d - W/k_u)² (about 3 % of the road work on this hump, and far more on short bumps).
    """
    tr = qcar_env.simulate(0.0, vehicle="passenger", damper="passive", road=BIG_OBSTACLES[0], duration=4.0)
    assert (tr.contact_force <= 0.0).any()
    scale = np.abs(tr.e_road).max()
    assert np.abs(_residual(tr, tr.e_stored)).max() <= 0.01 * scale


# ---------------------------------------------------------------- stiff Spencer in the car

# The ISO road by its sum of sinusoids: r(t) is then the same function of t at every sim_dt
# (the filtered-noise road draws one white-noise sample per sub-step, so its realisation
# depends on sim_dt).
ISO_C = {"kind": "iso8608", "class": "C", "method": "sinusoids", "speed": 20.0, "seed": 2024}


@pytest.mark.parametrize("volts", [0.0, 2.25])
def test_spencer_in_car_converges_at_default_steps(volts):
    kw = dict(vehicle="passenger", damper="spencer", road=ISO_C, duration=10.0, control_dt=0.01, record="control",
              voltage_lag=190.0)
    coarse = qcar_env.simulate(volts, sim_dt=1e-3, **kw)
    fine = qcar_env.simulate(volts, sim_dt=1e-4, **kw)
    for tr in (coarse, fine):
        assert not tr.terminated
        for name in ("z_s", "z_u", "ddz_s", "force", "damper_state_0", "damper_state_1"):
            assert np.isfinite(tr[name]).all(), name
        assert np.abs(tr.damper_state_1).max() <= SpencerParams().z_ss * (1 + 1e-12)
    rms = np.sqrt(np.mean(fine.z_s ** 2))
    assert rms > 1e-3
    assert np.abs(coarse.z_s - fine.z_s).max() < 0.02 * rms
    assert np.abs(coarse.travel - fine.travel).max() < 0.02 * np.sqrt(np.mean(fine.travel ** 2))
    # the comfort signal too (RMS of the difference against the RMS body acceleration)
    rms_a = np.sqrt(np.mean(fine.ddz_s ** 2))
    assert np.sqrt(np.mean((coarse.ddz_s - fine.ddz_s) ** 2)) < 0.02 * rms_a


@pytest.mark.parametrize("lag", [None, 190.0], ids=["no_lag", "lag190"])
def test_spencer_in_car_matches_radau(lag):
    """The passenger quarter car with Spencer's damper on a 3 Hz, 2 cm sine, written here from
    Spencer eqs. (5)-(7) (and, with the lag, Spencer's eq. (11) current driver from rest:
    u(t) = v (1 - exp(-η t))) and solved by Radau, vs the kernel's RK4 + exact z-map at 1 ms."""
    v_cmd, amp, f = 1.0, 0.02, 3.0
    w = 2.0 * math.pi * f
    ms, mu, ks, kt, cs = PAX["m_s"], PAX["m_u"], PAX["k_s"], PAX["k_t"], PAX["c_s_semi_active"]

    def fun(t, s):
        zs, zu, vs, vu, y, z = s
        u = v_cmd if lag is None else v_cmd * (1.0 - math.exp(-lag * t))
        alpha, c0, c1 = _spencer_coeffs(u)
        r = amp * math.sin(w * t)
        x, dx = zs - zu, vs - vu
        dy = (alpha * z + c0 * dx + SP["k0"] * (x - y)) / (c0 + c1)
        force = c1 * dy + SP["k1"] * x              # preload -k1 x0 absorbed in static equilibrium
        fs = ks * x + cs * dx + force
        return [vs, vu, -fs / ms, (fs + kt * (r - zu)) / mu, dy, _spencer_dz(dx - dy, z)]

    tr = qcar_env.simulate(v_cmd, vehicle="passenger", damper="spencer", voltage_lag=lag,
                           road={"kind": "sine", "amplitude": amp, "frequency": f}, duration=2.0)
    sol = solve_ivp(fun, (0.0, 2.0), np.zeros(6), method="Radau", rtol=1e-9, atol=1e-12, dense_output=True)
    assert sol.success
    ref = sol.sol(tr.t)
    rms = np.sqrt(np.mean(ref[0] ** 2))
    assert np.abs(tr.z_s - ref[0]).max() < 0.01 * rms
    assert np.abs(tr.travel - (ref[0] - ref[1])).max() < 1e-4
    assert np.abs(ref[5]).max() == pytest.approx(SpencerParams().z_ss, rel=1e-3)  # z saturated
