"""Tests for qcar_env.roads: ISO 8608 syntheses, the paper's excitations, obstacles, mixture,
determinism and replay, input validation, parameter randomisation and the PSD plot helper.

Reference facts: the paper's section 4 (its excitations) and ISO 8608:2016 (road classes).
Spatial PSDs are one-sided: G_d(n) = G(f)·V at n = f/V, with G(f) from scipy's Welch estimate.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import welch

from qcar_env import roads
from qcar_env.config import EnvConfig, _load_default_mixture
from qcar_env.env import QuarterCarMREnv
from qcar_env.roads import CLASS_GD0, N0, N_HI, N_LO
from qcar_env.roads.iso8608 import N_CUT

# Octave bands 0.02 * 2^k cycles/m, k = 0..6: [0.02, 0.04], ..., [1.28, 2.56] (inside ISO's 2.83).
OCTAVES = [(0.02 * 2.0**k, 0.04 * 2.0**k) for k in range(7)]
# ISO band RMS over [N_LO, N_HI] = sqrt(G_d(n0) n0^2 (1/N_LO - 1/N_HI)) (physics.md §3).
REF_RMS_MM = {"A": 3.8, "B": 7.6, "C": 15.2, "D": 30.5}
# Filtered-noise band variance with its first-order cut-off n_c = N_CUT, relative to the ISO line's:
# ∫ n0² Gd0/(n² + n_c²) dn / ∫ n0² Gd0/n² dn over [N_LO, N_HI].
FILTERED_BAND_VAR_RATIO = ((math.atan(N_HI / N_CUT) - math.atan(N_LO / N_CUT)) / N_CUT) / (1.0 / N_LO - 1.0 / N_HI)


def _iso_band_mean(gd0: float, a: float, b: float) -> float:
    """Mean of G_d(n0)(n/n0)^-2 over [a, b] (linear average, as the Welch bins are)."""
    return gd0 * N0**2 / (a * b)


def _lorentz_band_mean(gd0: float, a: float, b: float) -> float:
    """Mean over [a, b] of the filtered-noise target G_d(n0) n0²/(n² + n_c²)."""
    return gd0 * N0**2 / (N_CUT * (b - a)) * (math.atan(b / N_CUT) - math.atan(a / N_CUT))


def _spatial_psd(r: np.ndarray, dt: float, speed: float, seg_s: float = 40.0):
    f, p = welch(r, fs=1.0 / dt, nperseg=int(round(seg_s / dt)))
    return f / speed, p * speed


def _octave_means(n: np.ndarray, g: np.ndarray) -> np.ndarray:
    out = []
    for a, b in OCTAVES:
        m = (n >= a) & (n < b)
        assert m.sum() >= 8, f"octave [{a}, {b}] has only {m.sum()} Welch bins"
        out.append(g[m].mean())
    return np.array(out)


def _band_rms(r: np.ndarray, dt: float, speed: float, lo: float = N_LO, hi: float = N_HI) -> float:
    """RMS of r restricted to spatial frequencies [lo, hi] (FFT band limit, Parseval)."""
    x = np.fft.rfft(r - r.mean())
    n = np.fft.rfftfreq(len(r), dt) / speed
    p = np.abs(x) ** 2
    p[1:] *= 2.0
    m = (n >= lo) & (n <= hi)
    return math.sqrt(p[m].sum()) / len(r)


def _iso(cls, speed, method, seed, **kw):
    return {"kind": "iso8608", "class": cls, "speed": speed, "method": method, "seed": seed, **kw}


# ---------------------------------------------------------------------------------------------
# ISO 8608: spectra
# ---------------------------------------------------------------------------------------------

PSD_CASES = [(c, v, s) for s, (c, v) in enumerate([("A", 10.0), ("A", 25.0), ("C", 10.0), ("C", 25.0),
                                                    ("E", 10.0), ("E", 25.0)])]


@pytest.mark.parametrize("method", ["sinusoids", "filtered_noise"])
@pytest.mark.parametrize("cls,speed,seed", PSD_CASES)
def test_iso_psd_follows_class_line(method, cls, speed, seed):
    """Welch PSD in every octave 0.02-2.56 cycles/m within ±30% of G_d(n0)(n/n0)^-2.

    Sampled at a spatial step of 0.1 m (dt = 0.1/V: 10 ms at 10 m/s, 4 ms at 25 m/s), 2000 s,
    40 s Welch segments (>= 8 bins and ~100 half-overlapped averages in the lowest octave).
    For filtered_noise the sub-step dt is the noise's hold time; the check at the env's 1 ms
    is the test below. Expected deviations: filtered_noise ~-5% in the lowest octave (its
    first-order cut-off at n_c = n_lo/2) and ~+12% in the top one (held noise sampled at 0.1 m).
    """
    dt = 0.1 / speed
    _, r, _ = roads.profile(_iso(cls, speed, method, 100 + seed), 2000.0, dt)
    n, g = _spatial_psd(r, dt, speed)
    ratio = _octave_means(n, g) / np.array([_iso_band_mean(CLASS_GD0[cls], a, b) for a, b in OCTAVES])
    assert np.all(np.abs(ratio - 1.0) <= 0.30), f"{method} {cls} V={speed}: octave PSD / ISO = {ratio.round(3)}"


@pytest.mark.parametrize("method", ["sinusoids", "filtered_noise"])
def test_iso_psd_at_env_sim_dt(method):
    """The same check at the env's sim_dt = 1 ms (class C, 25 m/s, 1000 s)."""
    dt, speed = 1e-3, 25.0
    _, r, _ = roads.profile(_iso("C", speed, method, 7), 1000.0, dt)
    n, g = _spatial_psd(r, dt, speed)
    got = _octave_means(n, g)
    ratio = got / np.array([_iso_band_mean(CLASS_GD0["C"], a, b) for a, b in OCTAVES])
    assert np.all(np.abs(ratio - 1.0) <= 0.30), f"{method}: octave PSD / ISO = {ratio.round(3)}"
    if method == "filtered_noise":
        # at 1 ms the hold of w_k is negligible: the spectrum is the analytic first-order one
        lorentz = np.array([_lorentz_band_mean(CLASS_GD0["C"], a, b) for a, b in OCTAVES])
        assert np.all(np.abs(got / lorentz - 1.0) <= 0.15), f"PSD / (Gd0 n0²/(n²+n_c²)) = {(got / lorentz).round(3)}"


def test_iso_filtered_noise_gain_and_cutoff_pitfalls_absent():
    """physics.md §3: the 'often quoted' gain doubles the PSD, a cut-off at n0 makes it ~5x too
    low near the body mode. The generated road sits on the line in the 0.04-0.16 band."""
    speed, dt = 20.0, 0.005
    _, r, _ = roads.profile(_iso("C", speed, "filtered_noise", 3), 2000.0, dt)
    n, g = _spatial_psd(r, dt, speed)
    m = (n >= 0.04) & (n < 0.16)
    ratio = g[m].mean() / _iso_band_mean(CLASS_GD0["C"], 0.04, 0.16)
    assert 0.85 < ratio < 1.15, ratio


@pytest.mark.parametrize("cls", list(REF_RMS_MM))
def test_iso_band_rms_sinusoids(cls):
    """Sum of sinusoids: band variances are exact, so the 0.011-2.83 band RMS is within ±2%."""
    speed, dt = 20.0, 0.005
    _, r, _ = roads.profile(_iso(cls, speed, "sinusoids", 40 + ord(cls)), 1000.0, dt)
    rms_mm = 1e3 * _band_rms(r, dt, speed)
    assert rms_mm == pytest.approx(REF_RMS_MM[cls], rel=0.02)


@pytest.mark.parametrize("cls", list(REF_RMS_MM))
def test_iso_band_rms_filtered_noise_matches_its_spectrum(cls):
    """Filtered noise: band RMS = sqrt(FILTERED_BAND_VAR_RATIO) = 0.963 x the ISO value (its
    first-order roll-off below ~2 n_c), within ±6% (1000 s at 20 m/s)."""
    speed, dt = 20.0, 0.005
    _, r, _ = roads.profile(_iso(cls, speed, "filtered_noise", 40 + ord(cls)), 1000.0, dt)
    rms = _band_rms(r, dt, speed)
    expected = math.sqrt(CLASS_GD0[cls] * N0**2 * (1 / N_LO - 1 / N_HI) * FILTERED_BAND_VAR_RATIO)
    assert rms == pytest.approx(expected, rel=0.06)


@pytest.mark.parametrize("cls", list(REF_RMS_MM))
def test_iso_band_rms_filtered_noise_near_reference(cls):
    """The band RMS of a class road is within ±10% of the ISO reference for both methods
    (filtered_noise is ~3.7% low by construction: FILTERED_BAND_VAR_RATIO = 0.927 in variance)."""
    speed, dt = 20.0, 0.005
    _, r, _ = roads.profile(_iso(cls, speed, "filtered_noise", 40 + ord(cls)), 1000.0, dt)
    rms_mm = 1e3 * _band_rms(r, dt, speed)
    assert rms_mm == pytest.approx(REF_RMS_MM[cls], rel=0.10), (
        f"class {cls}: band RMS {rms_mm:.2f} mm vs ISO {REF_RMS_MM[cls]} mm")


def test_iso_bound_and_gd0_override_scale_the_spectrum():
    speed, dt = 20.0, 0.005
    base = _band_rms(roads.profile(_iso("C", speed, "sinusoids", 1), 300.0, dt)[1], dt, speed)
    for kw, factor in [({"bound": "lower"}, 0.5), ({"bound": "upper"}, 2.0), ({"gd0": 1e-6}, 1e-6 / CLASS_GD0["C"])]:
        spec = roads.resolve(_iso("C", speed, "sinusoids", 1, **kw))
        assert roads.gd0(spec) == pytest.approx(CLASS_GD0["C"] * factor)
        rms = _band_rms(roads.profile(spec, 300.0, dt)[1], dt, speed)
        assert rms == pytest.approx(base * math.sqrt(factor), rel=1e-9)


def test_iso_sinusoids_are_a_fixed_spatial_profile():
    """Sum of sinusoids: the same seed at another speed is the same profile in x = V t."""
    _, r10, _ = roads.profile(_iso("C", 10.0, "sinusoids", 8), 20.0, 2e-3)
    _, r20, _ = roads.profile(_iso("C", 20.0, "sinusoids", 8), 10.0, 1e-3)
    assert np.allclose(r10, r20, rtol=0, atol=1e-12)


def test_iso_class_table():
    assert list(CLASS_GD0) == list("ABCDEFGH")
    for i, c in enumerate("ABCDEFGH"):
        assert CLASS_GD0[c] == pytest.approx(16e-6 * 4**i)  # m^3, geometric means
    assert (N0, N_LO, N_HI) == (0.1, 0.011, 2.83)


@pytest.mark.parametrize("method", ["sinusoids", "filtered_noise"])
def test_iso_derivative_is_consistent(method):
    """r' returned with r is its time derivative (central differences at 1 ms)."""
    dt = 1e-3
    _, r, dr = roads.profile(_iso("C", 20.0, method, 5), 20.0, dt)
    fd = (r[2:] - r[:-2]) / (2 * dt)
    # filtered noise: r' jumps with w_k at each boundary; a central difference spans two sub-steps
    mid = 0.5 * (dr[:-2] + dr[1:-1]) if method == "filtered_noise" else dr[1:-1]
    assert np.all(np.isfinite(dr))
    err = np.sqrt(np.mean((fd - mid) ** 2)) / np.std(dr)
    assert err < 0.05, err


# ---------------------------------------------------------------------------------------------
# The paper's excitations (section 4)
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("name,freq", [("paper_sine_2.1", 2.1), ("paper_sine_20.8", 20.8)])
def test_paper_sines(name, freq):
    dt, duration = 1e-3, 20.0  # 20 s: integer numbers of cycles, bin spacing 0.05 Hz
    t, r, dr = roads.profile(name, duration, dt)
    x = r[:-1]
    spec = np.abs(np.fft.rfft(x)) * 2.0 / len(x)
    f = np.fft.rfftfreq(len(x), dt)
    k = int(np.argmax(spec))
    assert f[k] == pytest.approx(freq, abs=1e-9)
    assert spec[k] == pytest.approx(0.075, rel=1e-6)
    assert np.max(np.abs(r)) <= 0.075 + 1e-12 and np.max(np.abs(r)) > 0.0749
    assert r[0] == 0.0  # A sin(2π f t), phase 0
    assert np.max(np.abs(dr)) == pytest.approx(0.075 * 2 * math.pi * freq, rel=1e-4)


def test_paper_noise_range():
    dt = 1e-3
    spec = roads.resolve("paper_noise", np.random.default_rng(1))
    assert spec["amplitude"] == 0.075 and spec["sample_time"] == 0.02
    t, r, dr = roads.profile(spec, 200.0, dt)
    assert r.min() >= -0.0375 and r.max() <= 0.0375
    assert r.min() < -0.036 and r.max() > 0.036  # spans most of the range
    samples = r[::20]  # the i.i.d. samples sit at multiples of the 0.02 s sample time
    assert samples.std() == pytest.approx(0.075 / math.sqrt(12.0), rel=0.03)  # uniform
    assert abs(samples.mean()) < 4 * 0.075 / math.sqrt(12 * len(samples))
    # linear interpolation between the samples: r' finite, constant over each sample interval
    assert np.all(np.isfinite(dr)) and np.max(np.abs(dr)) <= 0.075 / 0.02 + 1e-9
    seg = dr[: 20 * 1000].reshape(1000, 20)
    assert np.allclose(seg, seg[:, :1], atol=1e-12)


def test_paper_step_rise():
    dt = 1e-5
    spec = roads.resolve("paper_step")
    assert (spec["height"], spec["t0"], spec["rise_time"]) == (0.075, 1.0, 0.01)
    t, r, dr = roads.profile(spec, 1.5, dt)
    before, ramp, after = t <= 1.0, (t > 1.0 + dt / 2) & (t < 1.01 - dt / 2), t >= 1.01 + dt / 2
    assert np.all(r[before] == 0.0) and np.all(dr[before] == 0.0)
    assert np.all(r[after] == 0.075) and np.all(dr[after] == 0.0)
    assert np.all((r[ramp] > 0.0) & (r[ramp] < 0.075)) and np.all(np.diff(r[ramp]) > 0)
    assert r[np.argmin(np.abs(t - 1.005))] == pytest.approx(0.0375, rel=1e-6)  # half-cosine midpoint
    assert np.all(np.isfinite(dr))
    assert dr.max() == pytest.approx(0.075 * math.pi / (2 * 0.01), rel=1e-4)  # 11.8 m/s, finite
    assert np.sum(0.5 * (dr[1:] + dr[:-1]) * np.diff(t)) == pytest.approx(0.075, rel=1e-6)  # ∫ r' dt = h


def test_paper_sine_noise_is_sine_plus_gaussian_noise():
    dt = 1e-3
    spec = roads.resolve("paper_sine_noise", np.random.default_rng(2))
    assert (spec["amplitude"], spec["frequency"], spec["noise_std"], spec["sample_time"]) == (0.075, 20.8, 0.0125, 0.02)
    t, r, dr = roads.profile(spec, 200.0, dt)
    noise = r - 0.075 * np.sin(2 * math.pi * 20.8 * t)
    samples = noise[::20]  # 10 000 samples at the 0.02 s sample instants
    assert samples.std() == pytest.approx(0.0125, rel=0.03)
    assert abs(samples.mean()) < 4 * 0.0125 / math.sqrt(len(samples))
    z = samples / samples.std()
    assert abs(np.mean(z**4) - 3.0) < 0.3  # Gaussian, not uniform (1.8)
    # between the sample instants the noise is linearly interpolated
    assert np.allclose(noise[10:-20:20], 0.5 * (noise[0:-30:20] + noise[20:-10:20]), atol=1e-12)
    dnoise = dr - 0.075 * 2 * math.pi * 20.8 * np.cos(2 * math.pi * 20.8 * t)
    assert np.all(np.isfinite(dnoise))


# ---------------------------------------------------------------------------------------------
# Obstacles
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("spec,height,length,speed,position", [
    ("bump", 0.08, 0.6, 10.0, 10.0),
    ("pothole", -0.06, 0.6, 10.0, 10.0),
    ("speed_hump", 0.08, 3.7, 8.0, 8.0),
    ({"kind": "bump", "height": 0.05, "length": 1.0, "speed": 5.0, "position": 20.0}, 0.05, 1.0, 5.0, 20.0),
    ({"kind": "pothole", "height": 0.03, "length": 0.5, "speed": 15.0, "position": 60.0}, -0.03, 0.5, 15.0, 60.0),
    ({"kind": "speed_hump", "height": 0.1, "speed": 4.0, "position": 5.0}, 0.1, 3.7, 4.0, 5.0),
])
def test_obstacle_shape(spec, height, length, speed, position):
    dt = 1e-4
    t0, dur = position / speed, length / speed
    t, r, dr = roads.profile(spec, t0 + dur + 1.0, dt)
    inside = (t > t0 + dt / 2) & (t < t0 + dur - dt / 2)
    outside = (t < t0 - dt / 2) | (t > t0 + dur + dt / 2)
    assert np.all(r[outside] == 0.0) and np.all(dr[outside] == 0.0)
    assert np.all(r[inside] * np.sign(height) > 0.0)
    peak = r.max() if height > 0 else r.min()
    assert peak == pytest.approx(height, rel=1e-4)
    assert t[np.argmax(np.abs(r))] == pytest.approx(t0 + dur / 2, abs=dt)
    assert np.count_nonzero(r) * dt == pytest.approx(dur, abs=2 * dt)  # duration L/V
    # haversine: (h/2)(1 - cos(2π (Vt - x0)/L))
    x = speed * t[inside] - position
    assert np.allclose(r[inside], 0.5 * height * (1 - np.cos(2 * math.pi * x / length)), atol=1e-12)
    assert np.max(np.abs(dr)) == pytest.approx(abs(height) * math.pi * speed / length, rel=1e-3)


@pytest.mark.parametrize("kind", ["bump", "pothole", "speed_hump"])
@pytest.mark.parametrize("method", ["filtered_noise", "sinusoids"])
def test_obstacle_on_iso_base(kind, method):
    dt = 1e-3
    spec = roads.resolve({"kind": kind, "speed": 12.0, "position": 24.0,
                          "base": {"class": "B", "method": method, "seed": 11}})
    base = spec["base"]
    assert base["kind"] == "iso8608" and base["speed"] == 12.0 and base["seed"] == 11
    bare = {k: v for k, v in spec.items() if k != "base"}
    t, r, dr = roads.profile(spec, 5.0, dt)
    _, rb, drb = roads.profile(base, 5.0, dt)
    _, ro, dro = roads.profile(bare, 5.0, dt)
    assert np.std(rb) > 1e-3  # the base road is really there
    assert np.allclose(r, rb + ro, rtol=0, atol=1e-15)
    assert np.allclose(dr, drb + dro, rtol=0, atol=1e-12)
    h = spec["height"] * (-1 if kind == "pothole" else 1)
    assert ro[np.argmin(np.abs(t - (2.0 + spec["length"] / 24.0)))] == pytest.approx(h, rel=1e-3)
    # the base's own speed can differ from the obstacle's when given explicitly
    other = roads.resolve({"kind": kind, "speed": 12.0, "base": {"speed": 20.0}}, np.random.default_rng(0))
    assert other["base"]["speed"] == 20.0


def test_spec_kinds_are_a_table_of_builders():
    """Every spec kind has its defaults and its builder (``spec.BUILDERS``), in one order; the
    packed row is its components in place; an unknown kind is refused naming the valid ones."""
    from qcar_env.roads import spec as road_spec
    from qcar_env.roads.registry import CODES, component

    assert tuple(road_spec.BUILDERS) == tuple(road_spec.DEFAULTS) == roads.KINDS
    pothole = roads.resolve({"kind": "pothole", "height": 0.05, "base": {"class": "A", "seed": 3}})
    comps = road_spec.components(pothole)
    assert comps[0] == component("haversine", height=-0.05, length=0.6, speed=10.0, position=10.0)
    assert comps[1] == road_spec.components(pothole["base"])[0] and comps[1][0] == CODES["iso_filtered"]
    row = roads.pack(pothole)
    assert row.tolist() == [x for c in comps for x in [*c, *[0.0] * (roads.ROAD_WIDTH // 2 - len(c))]]
    assert road_spec.components(roads.resolve("flat")) == [] and not roads.pack(roads.resolve("flat")).any()
    with pytest.raises(ValueError, match=r"unknown road kind 'ramp'; valid kinds: \['flat', 'sine'"):
        roads.pack({"kind": "ramp"})


def test_flat_road():
    t, r, dr = roads.profile("flat", 2.0, 1e-3)
    assert np.all(r == 0.0) and np.all(dr == 0.0) and len(t) == 2001


# ---------------------------------------------------------------------------------------------
# Determinism, seeds and replay
# ---------------------------------------------------------------------------------------------

RANDOM_SPECS = [
    {"kind": "iso8608", "method": "filtered_noise"},
    {"kind": "iso8608", "method": "sinusoids"},
    {"kind": "white_noise"},
    {"kind": "sine_noise"},
    {"kind": "bump", "base": {"class": "A"}},
]


@pytest.mark.parametrize("spec", RANDOM_SPECS, ids=lambda s: s["kind"] + "-" + s.get("method", ""))
def test_same_seed_same_road_different_seed_different_road(spec):
    a = roads.resolve(spec, np.random.default_rng(5))
    b = roads.resolve(spec, np.random.default_rng(5))
    c = roads.resolve(spec, np.random.default_rng(6))
    assert a == b and a != c
    assert roads.resolve(a) == a  # a resolved spec replays unchanged (nested base included)
    ra, rb, rc = (roads.profile(s, 30.0, 1e-3)[1] for s in (a, b, c))
    assert np.array_equal(ra, rb)
    assert not np.allclose(ra, rc)
    # explicit seeds: the road is a pure function of (spec, seed, t)
    seeded = {**spec, "base": {**spec["base"], "seed": 9}} if "base" in spec else {**spec, "seed": 9}
    assert np.array_equal(roads.profile(seeded, 5.0, 1e-3)[1], roads.profile(dict(seeded), 5.0, 1e-3)[1])


def test_unseeded_resolution_draws_fresh_seeds():
    seeds = {roads.resolve("iso_C")["seed"] for _ in range(5)}
    assert len(seeds) == 5
    assert all(isinstance(s, int) and 0 <= s < 2**53 for s in seeds)


def _episode(env, action=2.0, **reset_kw):
    _, info = env.reset(**reset_kw)
    trace = [info["road"]]
    a = np.array([action], dtype=np.float32)
    while True:
        _, _, terminated, truncated, step_info = env.step(a)
        trace.append(step_info["road"])
        if terminated or truncated:
            break
    return info, np.array(trace)


def test_env_road_spec_replays_the_episode_exactly():
    env = QuarterCarMREnv(info_keys=["road"])
    fresh = QuarterCarMREnv(info_keys=["road"])
    kinds = set()
    for seed in range(12):
        info, trace = _episode(env, seed=seed)
        assert len(trace) == 1001  # 10 s of 10 ms steps, plus the reset value
        kinds.add(info["road_spec"]["kind"])
        _, replay = _episode(env, options={"road": info["road_spec"]})
        assert np.array_equal(trace, replay), info["road_spec"]
        info2, again = _episode(fresh, seed=seed)  # a new env with the same seed
        assert info2["road_spec"] == info["road_spec"] and np.array_equal(trace, again)
    assert len(kinds) >= 3, kinds
    specs = [env.reset(seed=s)[1]["road_spec"] for s in range(20)]
    assert len({repr(s) for s in specs}) == 20  # different seeds, different roads


@pytest.mark.parametrize("road", ["iso_C", "paper_noise", "paper_sine_noise", {"kind": "pothole", "base": {"class": "B"}}])
def test_env_road_matches_profile(road):
    """info['road'] at every control step equals roads.profile at sim_dt (the docstring's claim:
    to rounding, as the step's road is the end of its last sub-step at t + h, sines are rotated
    and sampled roads interpolated from the left segment: within 1e-13 m) and
    reset(options={'road': spec}) replays a random scenario drawn at reset(seed=...)."""
    env = QuarterCarMREnv(road=road, info_keys=["road"])
    info, trace = _episode(env, seed=3)
    spec = info["road_spec"]
    assert spec == roads.resolve(spec)
    _, r, _ = roads.profile(spec, 10.0, env.config.sim_dt)
    np.testing.assert_allclose(trace, r[:: env.config.n_substeps], rtol=0, atol=1e-13)  # 0.1 pm
    _, replay = _episode(QuarterCarMREnv(info_keys=["road"]), options={"road": spec})
    assert np.array_equal(trace, replay)


# ---------------------------------------------------------------------------------------------
# The default mixture
# ---------------------------------------------------------------------------------------------

def _in_range(value, rule):
    if isinstance(rule, dict):
        (dist, arg), = rule.items()
        if dist in ("uniform", "log_uniform"):
            return arg[0] <= value <= arg[1]
        return value in arg
    return value == rule


def test_default_mixture_yields_every_kind_within_ranges():
    mixture = EnvConfig().road_mixture
    assert mixture == _load_default_mixture()
    rng = np.random.default_rng(2024)
    n_draws = 3000
    counts = {k: 0 for k in mixture}
    with_base = {k: 0 for k in mixture}
    for _ in range(n_draws):
        spec = roads.sample_mixture(mixture, rng)
        kind = spec["kind"]
        assert kind in mixture
        counts[kind] += 1
        assert spec == roads.resolve(spec)  # fully resolved, replayable
        for key, rule in mixture[kind].items():
            if key in ("weight", "base"):
                continue
            assert _in_range(spec[key], rule), (kind, key, spec[key], rule)
        if "seed" in spec:
            assert isinstance(spec["seed"], int) and 0 <= spec["seed"] < 2**53
        rule = mixture[kind].get("base")
        if spec.get("base") is not None:
            assert rule is not None, spec
            with_base[kind] += 1
            base = spec["base"]
            assert base["kind"] == "iso8608" and base["speed"] == spec["speed"]
            assert isinstance(base["seed"], int)
            for key, brule in rule.items():
                if key != "probability":
                    assert _in_range(base[key], brule), (kind, key, base[key], brule)
    total_w = sum(e["weight"] for e in mixture.values())
    for kind, entry in mixture.items():
        p = entry["weight"] / total_w
        expected, sd = n_draws * p, math.sqrt(n_draws * p * (1 - p))
        assert counts[kind] > 0, f"kind {kind!r} never drawn"
        assert abs(counts[kind] - expected) < 4.5 * sd, (kind, counts[kind], expected)
        prob = (entry.get("base") or {}).get("probability", 1.0) if entry.get("base") else 0.0
        if prob > 0:
            frac = with_base[kind] / counts[kind]
            assert abs(frac - prob) < 4.5 * math.sqrt(prob * (1 - prob) / counts[kind]) + 1e-9, (kind, frac)
        else:
            assert with_base[kind] == 0


def test_mixture_draws_are_deterministic_per_generator():
    mixture = EnvConfig().road_mixture
    a = [roads.sample_mixture(mixture, np.random.default_rng(9)) for _ in range(3)]
    b = [roads.sample_mixture(mixture, np.random.default_rng(9)) for _ in range(3)]
    assert a == b


# ---------------------------------------------------------------------------------------------
# Bad input
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("spec,words", [
    ({"kind": "gravel"}, ["kind", "'gravel'", "iso8608", "bump", "sine"]),
    ("iso_Z", ["scenario", "iso_C", "paper_step"]),
    ({"kind": "iso8608", "class": "Z"}, ["class", "'Z'", "'A'", "'H'"]),
    ({"kind": "iso8608", "method": "fft"}, ["method", "'fft'", "sinusoids", "filtered_noise"]),
    ({"kind": "iso8608", "bound": "max"}, ["bound", "mean", "lower", "upper"]),
    ({"kind": "iso8608", "speed": -10.0}, ["speed", "> 0"]),
    ({"kind": "bump", "speed": -1.0}, ["speed", "> 0"]),
    ({"kind": "sine", "amplitude": -0.01}, ["amplitude", "> 0"]),
    ({"kind": "white_noise", "amplitude": -0.01}, ["amplitude", "> 0"]),
    ({"kind": "sine_noise", "noise_std": -0.01}, ["noise_std", "> 0"]),
    ({"kind": "bump", "height": -0.05}, ["height", "> 0"]),
    ({"kind": "step", "rise_time": 0.0}, ["rise_time", "> 0"]),
    ({"kind": "sine", "frequency": float("nan")}, ["frequency", "finite"]),
    ({"kind": "sine", "amplitude": "big"}, ["amplitude", "number"]),
    ({"kind": "sine", "ampl": 0.01}, ["'ampl'", "amplitude", "frequency", "phase"]),
    ({"kind": "iso8608", "clas": "C"}, ["'clas'", "class", "speed", "method"]),
    ({"kind": "bump", "base": {"kind": "sine"}}, ["base", "iso8608"]),
    ({"kind": "bump", "base": {"class": "Q"}}, ["class", "'Q'", "'A'"]),
    ({"kind": "bump", "base": {"colour": "C"}}, ["'colour'", "class"]),
    ({"kind": "iso8608", "seed": -1}, ["seed"]),
    ({"kind": "iso8608", "n_waves": 0}, ["n_waves"]),
    ({"amplitude": 0.1}, ["kind", "iso8608"]),
])
def test_bad_road_specs(spec, words):
    with pytest.raises(ValueError) as exc:
        roads.resolve(spec)
    msg = str(exc.value)
    for w in words:
        assert w in msg, f"{w!r} not in {msg!r}"


def _zero_weights():
    return {k: {**v, "weight": 0.0} for k, v in _load_default_mixture().items()}


@pytest.mark.parametrize("mixture,words", [
    (_zero_weights(), ["weight", "sum"]),
    ({"gravel": {"weight": 1.0}}, ["kind", "'gravel'", "iso8608"]),
    ({"sine": {"amplitude": 0.01}}, ["weight", "sine"]),
    ({"sine": {"weight": -1.0}}, ["weight", "sine"]),
    ({"sine": {"weight": 1.0, "amplitude": {"normal": [0, 1]}}}, ["amplitude", "uniform", "log_uniform", "choice"]),
    ({"sine": {"weight": 1.0, "amplitude": {"uniform": [0.03, 0.01]}}}, ["amplitude", "lo <= hi"]),
    ({"sine": {"weight": 1.0, "amp": 0.01}}, ["'amp'", "amplitude"]),
    # the bad entry is not the one drawn by validate_mixture's single check draw
    ({"iso8608": {"weight": 0.9}, "sine": {"weight": 0.1, "amp": 0.01}}, ["'amp'", "amplitude"]),
    ({"iso8608": {"weight": 0.9}, "sine": {"weight": 0.1, "amplitude": {"uniform": [-0.01, 0.01]}}}, ["amplitude"]),
    ({"iso8608": {"weight": 1.0, "class": {"choice": ["C", "Z"]}}}, ["class", "'Z'"]),
    ({"bump": {"weight": 1.0, "base": {"probability": 1.5, "class": "A"}}}, ["probability"]),
    ({"bump": {"weight": 1.0, "base": {"probability": 0.0, "class": "Q"}}}, ["class", "'Q'"]),
], ids=["zero-weights", "unknown-kind", "no-weight", "negative-weight", "unknown-distribution", "lo>hi",
        "unknown-key", "unknown-key-in-undrawn-kind", "range-below-zero-in-undrawn-kind", "bad-choice",
        "probability>1", "bad-class-in-undrawn-base"])
def test_bad_mixtures(mixture, words):
    for check in (roads.validate_mixture, lambda m: EnvConfig.from_dict(road_mixture=m)):
        with pytest.raises(ValueError) as exc:
            check(mixture)
        msg = str(exc.value)
        for w in words:
            assert w in msg, f"{w!r} not in {msg!r}"


def test_bad_env_road_arguments():
    with pytest.raises(ValueError, match="valid kinds"):
        QuarterCarMREnv(road={"kind": "gravel"})
    env = QuarterCarMREnv(road="flat")
    with pytest.raises(ValueError, match="valid classes"):
        env.reset(options={"road": {"kind": "iso8608", "class": "Z"}})
    with pytest.raises(ValueError, match="road"):
        env.reset(options={"roads": "iso_C"})


# ---------------------------------------------------------------------------------------------
# Optional parameter randomisation
# ---------------------------------------------------------------------------------------------

def test_randomize_off_by_default():
    env = QuarterCarMREnv()
    assert dict(env.config.randomize) == {}
    _, info = env.reset(seed=0)
    assert "vehicle" not in info and "damper" not in info


def test_randomize_draws_are_in_range_and_deterministic():
    rnd = {"vehicle": {"m_s": {"uniform": [0.8, 1.2]}, "k_s": {"log_uniform": [0.5, 2.0]}},
           "damper": {"alpha_b": {"choice": [0.9, 1.1]}}}
    env = QuarterCarMREnv(randomize=rnd, road="paper_step", info_keys=["z_s"])
    v0, d0 = env.config.vehicle, env.config.damper
    seen = []
    for seed in range(20):
        _, info = env.reset(seed=seed)
        veh, dmp = info["vehicle"], info["damper"]
        assert 0.8 * v0.m_s <= veh["m_s"] <= 1.2 * v0.m_s
        assert 0.5 * v0.k_s <= veh["k_s"] <= 2.0 * v0.k_s
        assert veh["m_u"] == v0.m_u and veh["c_u"] == v0.c_u  # not randomised
        assert dmp["model"] == d0.name
        assert dmp["alpha_b"] in (pytest.approx(0.9 * d0.alpha_b), pytest.approx(1.1 * d0.alpha_b))
        assert dmp["alpha_a"] == d0.alpha_a
        _, again = env.reset(seed=seed)
        assert again["vehicle"] == veh and again["damper"] == dmp
        seen.append(veh["m_s"])
    assert len(set(seen)) == 20
    # the road is drawn before the parameters: randomisation does not change a seed's road
    plain = QuarterCarMREnv()
    shaken = QuarterCarMREnv(randomize=rnd)
    for seed in range(5):
        assert plain.reset(seed=seed)[1]["road_spec"] == shaken.reset(seed=seed)[1]["road_spec"]
    # the drawn plant is the one simulated: two seeds, same road, different body motion
    traces = []
    for seed in (0, 1):
        env.reset(seed=seed)
        traces.append([env.step(np.array([1.0], np.float32))[4]["z_s"] for _ in range(200)])
    assert not np.allclose(traces[0], traces[1])


def test_randomize_bad_input():
    with pytest.raises(ValueError, match="m_s"):
        QuarterCarMREnv(randomize={"vehicle": {"m_s": {"uniform": [1.2, 0.8]}}})
    with pytest.raises(ValueError, match="valid"):
        QuarterCarMREnv(randomize={"vehicle": {"mass": {"uniform": [0.8, 1.2]}}})
    with pytest.raises(ValueError, match="valid groups"):
        QuarterCarMREnv(randomize={"tyre": {"k_u": {"uniform": [0.8, 1.2]}}})


# ---------------------------------------------------------------------------------------------
# Plot helper
# ---------------------------------------------------------------------------------------------

def test_plot_psd_returns_axes_and_saves_png(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.axes import Axes

    ax = roads.plot_psd({"kind": "iso8608", "class": "C", "seed": 1}, duration=120.0)
    assert isinstance(ax, Axes)
    assert len(ax.lines) >= 1 + 8  # the generated PSD and the eight class lines
    assert ax.get_xscale() == "log" and ax.get_yscale() == "log"
    x, y = ax.lines[0].get_data()
    assert len(x) > 100 and np.all(np.isfinite(y)) and np.all(y >= 0)
    out = tmp_path / "psd.png"
    ax.figure.savefig(out)
    data = out.read_bytes()
    assert len(data) > 5000 and data[:8] == b"\x89PNG\r\n\x1a\n"
    # an Axes passed in is drawn on and returned
    from matplotlib.figure import Figure

    own = Figure().add_subplot()
    assert roads.plot_psd("iso_A", duration=60.0, ax=own, classes="A") is own
    assert len(own.lines) == 2
