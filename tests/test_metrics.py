"""Tests for qcar_env.metrics (ISO 2631-1 W_k weighting, comfort and suspension metrics)."""

import math

import numpy as np
import pytest
from scipy import signal

from qcar_env import metrics

DT = 1e-3  # 1 kHz
FS = 1.0 / DT

# ISO 2631-1:1997 W_k check values |H(f)|.
ISO_WK_TABLE = [
    (0.5, 0.418),
    (1.0, 0.482),
    (2.0, 0.531),
    (4.0, 0.967),
    (5.0, 1.039),
    (6.3, 1.054),
    (8.0, 1.036),
    (12.5, 0.902),
    (20.0, 0.636),
]


def _time(duration, dt=DT):
    return np.arange(int(round(duration / dt))) * dt


# ----------------------------------------------------------------- W_k weighting
@pytest.mark.parametrize("f, expected", ISO_WK_TABLE)
def test_wk_analog_matches_iso_table(f, expected):
    assert abs(metrics.wk_analog(f)) == pytest.approx(expected, rel=0.01)


def test_wk_analog_is_vectorised_and_complex():
    h = metrics.wk_analog([1.0, 5.0, 8.0])
    assert h.shape == (3,) and np.iscomplexobj(h)


def test_wk_sos_matches_analog_at_1khz():
    sos = metrics.wk_sos(FS)
    assert sos.shape == (4, 6)
    np.testing.assert_allclose(sos[:, 3], 1.0)
    f = np.linspace(0.5, 50.0, 400)
    _, h = signal.sosfreqz(sos, worN=f, fs=FS)
    ratio = np.abs(h) / np.abs(metrics.wk_analog(f))
    assert np.max(np.abs(ratio - 1.0)) < 0.01


@pytest.mark.parametrize("fs", [10.0, 49.9, 0.0, -1000.0, math.nan, math.inf])
def test_wk_sos_rejects_bad_rates(fs):
    with pytest.raises(ValueError, match="fs"):
        metrics.wk_sos(fs)


@pytest.mark.parametrize("f", [1.0, 5.0, 8.0])
def test_frequency_weighted_rms_of_unit_sine(f):
    t = _time(20.0)
    a = np.sin(2 * np.pi * f * t)
    expected = abs(metrics.wk_analog(f)) / math.sqrt(2.0)
    assert metrics.frequency_weighted_rms(a, DT, skip=8.0) == pytest.approx(expected, rel=0.01)


def test_wk_filter_2d_rows_match_1d():
    t = _time(2.0)
    a = np.vstack([np.sin(2 * np.pi * 3 * t), 0.5 * np.cos(2 * np.pi * 7 * t)])
    aw = metrics.wk_filter(a, DT)
    assert aw.shape == a.shape
    np.testing.assert_allclose(aw[1], metrics.wk_filter(a[1], DT))
    r = metrics.frequency_weighted_rms(a, DT, skip=0.5)
    assert isinstance(r, np.ndarray) and r.shape == (2,)
    assert r[0] == pytest.approx(metrics.frequency_weighted_rms(a[0], DT, skip=0.5))


# ----------------------------------------------------------------- VDV, crest factor
def test_vdv_unweighted_sine_analytic():
    amp, f, duration = 2.0, 2.0, 5.0  # integer number of periods
    t = _time(duration)
    a = amp * np.sin(2 * np.pi * f * t)
    expected = (3.0 / 8.0 * amp**4 * duration) ** 0.25
    assert metrics.vdv(a, DT, weighted=False) == pytest.approx(expected, rel=1e-6)


def test_vdv_weighted_sine_steady_state():
    amp, f, skip, duration = 1.5, 5.0, 6.0, 16.0
    t = _time(duration)
    a = amp * np.sin(2 * np.pi * f * t)
    aw_amp = amp * abs(metrics.wk_analog(f))
    expected = (3.0 / 8.0 * aw_amp**4 * (duration - skip)) ** 0.25
    assert metrics.vdv(a, DT, skip=skip) == pytest.approx(expected, rel=0.01)


def test_crest_factor():
    t = _time(10.0)
    a = np.sin(2 * np.pi * 5.0 * t)
    assert metrics.crest_factor(a, DT, weighted=False) == pytest.approx(math.sqrt(2.0), rel=1e-6)
    assert metrics.crest_factor(a, DT, skip=5.0) == pytest.approx(math.sqrt(2.0), rel=0.01)
    impulsive = np.zeros_like(t)
    impulsive[::2000] = 1.0  # sparse spikes: crest factor sqrt(2000)
    assert metrics.crest_factor(impulsive, DT, weighted=False) == pytest.approx(math.sqrt(2000.0))
    assert math.isnan(metrics.crest_factor(np.zeros(100), DT, weighted=False))


# ----------------------------------------------------------------- comfort categories
@pytest.mark.parametrize(
    "a, label",
    [
        (0.0, "not uncomfortable"),
        (0.3149, "not uncomfortable"),
        (0.315, "a little uncomfortable"),
        (0.4999, "a little uncomfortable"),
        (0.5, "fairly uncomfortable"),  # overlap 0.5-0.63: most severe band
        (0.63, "fairly uncomfortable"),
        (0.7999, "fairly uncomfortable"),
        (0.8, "uncomfortable"),
        (1.0, "uncomfortable"),
        (1.2499, "uncomfortable"),
        (1.25, "very uncomfortable"),
        (1.6, "very uncomfortable"),
        (2.0, "very uncomfortable"),  # "> 2" is extremely
        (2.0001, "extremely uncomfortable"),
        (10.0, "extremely uncomfortable"),
    ],
)
def test_comfort_category_boundaries(a, label):
    assert metrics.comfort_category(a) == label
    assert label in metrics.COMFORT_LABELS


@pytest.mark.parametrize("a", [-0.1, math.nan, math.inf])
def test_comfort_category_rejects_bad_values(a):
    with pytest.raises(ValueError, match="a_w_rms"):
        metrics.comfort_category(a)


# ----------------------------------------------------------------- rms / peak
def test_rms_and_peak_known_signals():
    assert metrics.rms(np.full(50, -3.0)) == pytest.approx(3.0)
    assert metrics.rms(np.tile([2.0, -2.0], 10)) == pytest.approx(2.0)
    t = _time(1.0)
    assert metrics.rms(4.0 * np.sin(2 * np.pi * 3.0 * t)) == pytest.approx(4.0 / math.sqrt(2.0))
    assert metrics.rms([100.0, 1.0, -1.0], skip_samples=1) == pytest.approx(1.0)
    assert metrics.peak([-5.0, 3.0, 4.9]) == 5.0
    assert isinstance(metrics.rms([1.0, 2.0]), float)
    np.testing.assert_allclose(metrics.rms([[1.0, 1.0], [3.0, -3.0]]), [1.0, 3.0])
    np.testing.assert_allclose(metrics.peak([[1.0, -2.0], [3.0, -0.5]]), [2.0, 3.0])
    with pytest.raises(ValueError, match="skip_samples"):
        metrics.rms([1.0, 2.0], skip_samples=2)


# ----------------------------------------------------------------- settling time
TAU = 0.2
T_SETTLE_2PCT = TAU * math.log(50.0)


@pytest.mark.parametrize("reference", [1.0, None])
def test_settling_time_exponential(reference):
    t = _time(5.0)
    x = 1.0 - np.exp(-t / TAU)
    ts = metrics.settling_time(t, x, reference=reference)
    assert T_SETTLE_2PCT <= ts + 1e-12 and ts < T_SETTLE_2PCT + DT


def test_settling_time_with_t0_and_absolute_band():
    t = _time(5.0)
    t0 = 0.3
    x = np.where(t >= t0, 2.0 * (1.0 - np.exp(-(t - t0) / TAU)), 0.0)
    ts = metrics.settling_time(t, x, t0=t0, reference=2.0)
    assert abs(ts - T_SETTLE_2PCT) <= DT
    # absolute band 0.01 around 2.0 -> 2 exp(-t/tau) <= 0.01
    ts_abs = metrics.settling_time(t, x, t0=t0, reference=2.0, absolute_band=0.01)
    assert abs(ts_abs - TAU * math.log(200.0)) <= DT
    # decay towards zero: same 2 % of step definition
    y = np.exp(-t / TAU)
    assert abs(metrics.settling_time(t, y, reference=0.0) - T_SETTLE_2PCT) <= DT


def test_settling_time_never_and_always():
    t = _time(3.0)
    x = np.cos(2 * np.pi * 2.0 * t)  # last sample ~1: outside the band
    assert metrics.settling_time(t, x, reference=0.0, absolute_band=0.1) == math.inf
    assert metrics.settling_time(t, x, reference=0.0) == math.inf  # 2 % of |0 - 1|
    # by definition only the tail counts: a sine ending at a zero crossing is
    # "settled" for its last few samples (|sin| <= 0.1 from t = 3 - asin(0.1)/(4 pi))
    y = np.sin(2 * np.pi * 2.0 * t)
    ts = metrics.settling_time(t, y, reference=0.0, absolute_band=0.1)
    assert abs(ts - (3.0 - math.asin(0.1) / (4 * math.pi))) <= DT
    assert metrics.settling_time(t, np.full_like(t, 1.0), absolute_band=0.01) == 0.0


def test_settling_time_bad_inputs():
    t = _time(1.0)
    with pytest.raises(ValueError, match="equal length"):
        metrics.settling_time(t, t[:-1])
    with pytest.raises(ValueError, match="increasing"):
        metrics.settling_time(t[::-1], t)
    with pytest.raises(ValueError, match="t0"):
        metrics.settling_time(t, t, t0=5.0)


# ----------------------------------------------------------------- road holding / damper
def test_tyre_load_and_lift_off():
    ratio = metrics.dynamic_tyre_load_ratio([-400.0, 0.0, 800.0], 4000.0)
    np.testing.assert_allclose(ratio, [-0.1, 0.0, 0.2])
    t = _time(1.0)
    f_dyn = 0.3 * 4000.0 * np.sin(2 * np.pi * 5.0 * t)
    assert metrics.rms_tyre_load_ratio(f_dyn, 4000.0) == pytest.approx(0.3 / math.sqrt(2.0))
    assert metrics.lift_off_fraction([1.0, 0.0, -1.0, 2.0]) == 0.5
    assert metrics.lift_off_fraction(np.ones(10)) == 0.0
    with pytest.raises(ValueError, match="static_load"):
        metrics.dynamic_tyre_load_ratio([1.0], 0.0)


def test_energy_dissipated_viscous_sine():
    c, v_amp, f, duration = 1500.0, 0.3, 2.0, 3.0
    t = np.arange(int(round(duration / DT)) + 1) * DT  # includes t = duration
    v = v_amp * np.sin(2 * np.pi * f * t)
    expected = c * v_amp**2 * duration / 2.0  # c * int v^2 dt
    assert metrics.energy_dissipated(c * v, v, DT) == pytest.approx(expected, rel=1e-9)
    with pytest.raises(ValueError, match="shapes"):
        metrics.energy_dissipated(v, v[:-1], DT)


# ----------------------------------------------------------------- bad inputs
@pytest.mark.parametrize(
    "func",
    [
        lambda x, dt: metrics.wk_filter(x, dt),
        lambda x, dt: metrics.frequency_weighted_rms(x, dt),
        lambda x, dt: metrics.vdv(x, dt),
        lambda x, dt: metrics.crest_factor(x, dt),
        lambda x, dt: metrics.energy_dissipated(x, x, dt),
    ],
)
def test_bad_inputs_raise(func):
    x = np.ones(100)
    with pytest.raises(ValueError, match="empty"):
        func(np.array([]), DT)
    for dt in (0.0, -1e-3, math.nan, math.inf):
        with pytest.raises(ValueError, match="dt"):
            func(x, dt)
    with pytest.raises(ValueError, match="non-finite"):
        func(np.array([1.0, math.nan, 2.0]), DT)


def test_empty_and_skip_errors():
    for f in (metrics.rms, metrics.peak, metrics.lift_off_fraction):
        with pytest.raises(ValueError, match="empty"):
            f([])
    with pytest.raises(ValueError, match="skip"):
        metrics.frequency_weighted_rms(np.ones(100), DT, skip=1.0)
    with pytest.raises(ValueError, match="skip"):
        metrics.vdv(np.ones(100), DT, skip=-1.0)


# ----------------------------------------------------------------- summarize
STATIC = 4000.0


def _synthetic_traj(duration=12.0, step_time=3.0):
    t = _time(duration)
    z_s = np.where(t >= step_time, 0.05 * (1.0 - np.exp(-(t - step_time) / TAU)), 0.0)
    ddz_s = 1.5 * np.sin(2 * np.pi * 5.0 * t)
    travel = 0.02 * np.sin(2 * np.pi * 2.0 * t)
    dtravel = 0.02 * 2 * np.pi * 2.0 * np.cos(2 * np.pi * 2.0 * t)
    tyre_force = 0.1 * STATIC * np.sin(2 * np.pi * 3.0 * t)
    contact_force = STATIC * (1.0 + 1.5 * np.sin(2 * np.pi * 1.0 * t))
    return {
        "t": t,
        "z_s": z_s,
        "ddz_s": ddz_s,
        "travel": travel,
        "dtravel": dtravel,
        "tyre_force": tyre_force,
        "contact_force": contact_force,
        "force": 1000.0 * dtravel,
        "voltage": np.where(t >= 2.0, 2.0, 0.0),
        "reward": np.full(120, -0.5),
    }


def test_summarize_values():
    traj = _synthetic_traj()
    skip, step_time = 2.0, 3.0
    s = metrics.summarize(traj, DT, STATIC, skip=skip, step_time=step_time)
    assert tuple(s) == metrics.SUMMARY_KEYS
    assert all(isinstance(v, float) for v in s.values())

    t = traj["t"]
    sel = t >= skip
    aw_amp = 1.5 * abs(metrics.wk_analog(5.0))
    span = t[-1] + DT - skip  # analysed duration
    assert s["rms_body_displacement"] == pytest.approx(np.sqrt(np.mean(traj["z_s"][sel] ** 2)))
    assert s["peak_body_displacement"] == pytest.approx(0.05, rel=1e-6)
    assert s["rms_body_acceleration"] == pytest.approx(1.5 / math.sqrt(2.0), rel=1e-6)
    assert s["wk_rms_body_acceleration"] == pytest.approx(aw_amp / math.sqrt(2.0), rel=0.02)
    assert s["vdv_body_acceleration"] == pytest.approx((3.0 / 8.0 * aw_amp**4 * span) ** 0.25, rel=0.02)
    assert s["crest_factor"] == pytest.approx(math.sqrt(2.0), rel=0.02)
    assert s["rms_travel"] == pytest.approx(0.02 / math.sqrt(2.0), rel=1e-6)
    assert s["max_travel"] == pytest.approx(0.02, rel=1e-6)
    assert s["rms_tyre_load_ratio"] == pytest.approx(0.1 / math.sqrt(2.0), rel=1e-6)
    lift = (math.pi - 2.0 * math.asin(2.0 / 3.0)) / (2.0 * math.pi)  # sin <= -2/3
    assert s["lift_off_fraction"] == pytest.approx(lift, abs=2e-3)
    assert abs(s["settling_time"] - T_SETTLE_2PCT) <= DT
    v_amp = 0.02 * 2 * np.pi * 2.0
    assert s["energy_dissipated"] == pytest.approx(1000.0 * v_amp**2 * span / 2.0, rel=1e-3)
    assert s["mean_voltage"] == pytest.approx(2.0)  # zero-voltage samples before skip excluded
    assert s["return"] == pytest.approx(-60.0)  # reward is not skipped


def test_summarize_optional_keys_absent():
    traj = _synthetic_traj()
    del traj["reward"], traj["contact_force"]
    s = metrics.summarize(traj, DT, STATIC)
    assert set(s) == set(metrics.SUMMARY_KEYS)
    assert math.isnan(s["return"])
    assert math.isnan(s["settling_time"])
    assert s["lift_off_fraction"] == 0.0


def test_summarize_bad_inputs():
    traj = _synthetic_traj(duration=2.0)
    with pytest.raises(ValueError, match="missing"):
        metrics.summarize({k: v for k, v in traj.items() if k != "ddz_s"}, DT, STATIC)
    with pytest.raises(ValueError, match="samples"):
        metrics.summarize({**traj, "travel": traj["travel"][:-1]}, DT, STATIC)
    with pytest.raises(ValueError, match="dt"):
        metrics.summarize(traj, math.nan, STATIC)
    with pytest.raises(ValueError, match="dt"):
        metrics.summarize(traj, 2 * DT, STATIC)
    with pytest.raises(ValueError, match="static_load"):
        metrics.summarize(traj, DT, -1.0)
    with pytest.raises(ValueError, match="skip"):
        metrics.summarize(traj, DT, STATIC, skip=10.0)
    with pytest.raises(ValueError, match="empty"):
        metrics.summarize({**traj, "t": np.array([])}, DT, STATIC)
