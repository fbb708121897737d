"""Ride-comfort, road-holding and suspension metrics computed from recorded arrays.

Comfort metrics follow ISO 2631-1:1997 ("Mechanical vibration and shock --
Evaluation of human exposure to whole-body vibration"): the W_k frequency
weighting for vertical vibration (Annex A), the weighted r.m.s. value
(clause 6.1), the crest factor and the vibration dose value (clause 6.3) and
the comfort reactions of Annex C.  Road-holding and suspension-travel metrics
follow Savaresi et al. (2010), "Semi-Active Suspension Control Design for
Vehicles", ch. 2 (RMS of the dynamic tyre load normalised by the static load,
RMS/maximum of the suspension travel).

Conventions: every signal function takes time on the last axis, rejects empty
or non-finite input with ``ValueError`` and returns a Python ``float`` for a
1-D signal (an array of per-row values for N-D input).  This module only
evaluates arrays; it contains no simulation code.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike
from scipy import signal
from scipy.integrate import trapezoid

__all__ = [
    "COMFORT_LABELS",
    "SUMMARY_KEYS",
    "comfort_category",
    "crest_factor",
    "dynamic_tyre_load_ratio",
    "energy_dissipated",
    "frequency_weighted_rms",
    "lift_off_fraction",
    "peak",
    "rms",
    "rms_tyre_load_ratio",
    "settling_time",
    "summarize",
    "vdv",
    "wk_analog",
    "wk_filter",
    "wk_sos",
]

# ISO 2631-1:1997 Table A.2, weighting W_k (frequencies in Hz).
_F1, _Q1 = 0.4, 1.0 / math.sqrt(2.0)  # band-limiting high-pass
_F2, _Q2 = 100.0, 1.0 / math.sqrt(2.0)  # band-limiting low-pass
_F3, _F4, _Q4 = 12.5, 12.5, 0.63  # acceleration-velocity transition
_F5, _F6, _Q5, _Q6 = 2.37, 3.35, 0.91, 0.91  # upward step
_MIN_FS = 50.0  # Hz; below this the discrete W_k is meaningless

#: Annex C comfort reactions, least to most severe.
COMFORT_LABELS: tuple[str, ...] = (
    "not uncomfortable",
    "a little uncomfortable",
    "fairly uncomfortable",
    "uncomfortable",
    "very uncomfortable",
    "extremely uncomfortable",
)

#: Keys returned by :func:`summarize`, in order.
SUMMARY_KEYS: tuple[str, ...] = (
    "rms_body_displacement",
    "peak_body_displacement",
    "rms_body_acceleration",
    "wk_rms_body_acceleration",
    "vdv_body_acceleration",
    "crest_factor",
    "rms_travel",
    "max_travel",
    "rms_tyre_load_ratio",
    "lift_off_fraction",
    "settling_time",
    "energy_dissipated",
    "mean_voltage",
    "return",
)

_REQUIRED_TRAJ_KEYS = ("t", "z_s", "ddz_s", "travel", "tyre_force", "force", "dtravel", "voltage")


# --------------------------------------------------------------------------- helpers
def _signal(x: ArrayLike, name: str = "signal") -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.ndim == 0:
        raise ValueError(f"{name} must be an array with time on the last axis, got a scalar")
    if a.shape[-1] == 0 or a.size == 0:
        raise ValueError(f"{name} is empty")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains non-finite values (NaN or inf)")
    return a


def _positive(value: float, name: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(v) or v <= 0.0:
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return v


def _nonnegative(value: float, name: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(v) or v < 0.0:
        raise ValueError(f"{name} must be finite and >= 0, got {value!r}")
    return v


def _out(v: np.ndarray | float) -> float | np.ndarray:
    v = np.asarray(v, dtype=float)
    return float(v) if v.ndim == 0 else v


def _skip_samples(skip: float, dt: float, n: int) -> int:
    """Index of the first sample with t = k*dt >= skip."""
    skip = _nonnegative(skip, "skip")
    k = int(math.ceil(skip / dt - 1e-9))
    if k >= n:
        raise ValueError(f"skip={skip} s removes all {n} samples (record length {n * dt:g} s)")
    return k


# --------------------------------------------------------------------------- W_k weighting
def wk_analog(f: ArrayLike) -> np.ndarray:
    """Complex analog W_k response H(j2πf) at frequencies ``f`` [Hz] (ISO 2631-1:1997, Annex A).

    H = H_h·H_l·H_t·H_s (band-limiting high/low-pass, a-v transition, upward step);
    the peak is not renormalised (|H| ≈ 1.05 near 6.3 Hz).
    """
    s = 2j * np.pi * np.asarray(f, dtype=float)
    w1, w2, w3, w4, w5, w6 = (2 * np.pi * fi for fi in (_F1, _F2, _F3, _F4, _F5, _F6))
    h_h = s**2 / (s**2 + w1 * s / _Q1 + w1**2)
    h_l = w2**2 / (s**2 + w2 * s / _Q2 + w2**2)
    h_t = (1 + s / w3) / (1 + s / (_Q4 * w4) + s**2 / w4**2)
    h_s = (w5 / w6) ** 2 * (1 + s / (_Q5 * w5) + s**2 / w5**2) / (1 + s / (_Q6 * w6) + s**2 / w6**2)
    return h_h * h_l * h_t * h_s


def wk_sos(fs: float) -> np.ndarray:
    """Second-order sections of the W_k weighting (ISO 2631-1:1997, Annex A) at rate ``fs`` [Hz].

    Each of the four analog stages is mapped with the plain (not prewarped)
    bilinear transform; at fs = 1 kHz the magnitude is within 1 % of the
    analog one up to 50 Hz.  Raises ``ValueError`` for fs < 50 Hz.
    """
    fs = _positive(fs, "fs")
    if fs < _MIN_FS:
        raise ValueError(
            f"sampling rate fs={fs:g} Hz is too low for the W_k weighting (need fs >= {_MIN_FS:g} Hz)"
        )
    w1, w2, w3, w4, w5, w6 = (2 * np.pi * fi for fi in (_F1, _F2, _F3, _F4, _F5, _F6))
    stages = (  # (numerator, denominator) in descending powers of s
        ([1.0, 0.0, 0.0], [1.0, w1 / _Q1, w1**2]),
        ([0.0, 0.0, w2**2], [1.0, w2 / _Q2, w2**2]),
        ([0.0, 1.0 / w3, 1.0], [1.0 / w4**2, 1.0 / (_Q4 * w4), 1.0]),
        (
            [(w5 / w6) ** 2 * c for c in (1.0 / w5**2, 1.0 / (_Q5 * w5), 1.0)],
            [1.0 / w6**2, 1.0 / (_Q6 * w6), 1.0],
        ),
    )
    sos = np.empty((len(stages), 6))
    for i, (b, a) in enumerate(stages):
        bz, az = signal.bilinear(b, a, fs=fs)
        sos[i, :3] = bz / az[0]
        sos[i, 3:] = az / az[0]
    return sos


def wk_filter(acceleration: ArrayLike, dt: float) -> np.ndarray:
    """W_k-weighted acceleration a_w(t) (ISO 2631-1:1997, Annex A), same shape as the input.

    Time is the last axis (1-D, or 2-D with one signal per row); zero initial state.
    """
    a = _signal(acceleration, "acceleration")
    dt = _positive(dt, "dt")
    return signal.sosfilt(wk_sos(1.0 / dt), a, axis=-1)


def frequency_weighted_rms(acceleration: ArrayLike, dt: float, skip: float = 0.0) -> float | np.ndarray:
    """Weighted r.m.s. acceleration a_w (ISO 2631-1:1997, eq. 1, W_k weighting).

    The first ``skip`` seconds of the weighted signal (filter transient) are dropped.
    """
    aw = wk_filter(acceleration, dt)
    k = _skip_samples(skip, float(dt), aw.shape[-1])
    return rms(aw[..., k:])


def vdv(acceleration: ArrayLike, dt: float, weighted: bool = True, skip: float = 0.0) -> float | np.ndarray:
    """Fourth-power vibration dose value VDV = (∫ a_w⁴ dt)^(1/4) [m/s^1.75] (ISO 2631-1:1997, eq. 8).

    Recommended instead of the r.m.s. when the crest factor exceeds 9.  The
    integral is the rectangle sum Σ a⁴·dt over samples with t >= ``skip``;
    ``weighted=False`` uses the raw acceleration.
    """
    dt = _positive(dt, "dt")
    a = wk_filter(acceleration, dt) if weighted else _signal(acceleration, "acceleration")
    k = _skip_samples(skip, dt, a.shape[-1])
    return _out((np.sum(a[..., k:] ** 4, axis=-1) * dt) ** 0.25)


def crest_factor(acceleration: ArrayLike, dt: float, weighted: bool = True, skip: float = 0.0) -> float | np.ndarray:
    """Crest factor max|a_w| / rms(a_w) (ISO 2631-1:1997, 6.2.1); NaN for an all-zero signal."""
    dt = _positive(dt, "dt")
    a = wk_filter(acceleration, dt) if weighted else _signal(acceleration, "acceleration")
    a = a[..., _skip_samples(skip, dt, a.shape[-1]):]
    pk, r = np.max(np.abs(a), axis=-1), np.sqrt(np.mean(a**2, axis=-1))
    with np.errstate(invalid="ignore", divide="ignore"):
        return _out(np.where(r > 0, pk / np.where(r > 0, r, 1.0), np.nan))


def comfort_category(a_w_rms: float) -> str:
    """Annex C comfort reaction (ISO 2631-1:1997) for a weighted r.m.s. acceleration [m/s²].

    Annex C bands overlap (0.315–0.63, 0.5–1, 0.8–1.6, 1.25–2.5, > 2); a value
    gets the most severe band that contains it, i.e. the thresholds are
    < 0.315 not, [0.315, 0.5) a little, [0.5, 0.8) fairly, [0.8, 1.25)
    uncomfortable, [1.25, 2] very, > 2 extremely uncomfortable.
    """
    a = _nonnegative(a_w_rms, "a_w_rms")
    if a > 2.0:
        return COMFORT_LABELS[5]
    for label, lower in zip(COMFORT_LABELS[4:0:-1], (1.25, 0.8, 0.5, 0.315)):
        if a >= lower:
            return label
    return COMFORT_LABELS[0]


# --------------------------------------------------------------------------- generic signal metrics
def rms(x: ArrayLike, skip_samples: int = 0) -> float | np.ndarray:
    """Root-mean-square along the last axis, ignoring the first ``skip_samples`` samples."""
    a = _signal(x, "x")
    k = int(skip_samples)
    if k < 0 or k >= a.shape[-1]:
        raise ValueError(f"skip_samples must be in [0, {a.shape[-1] - 1}], got {skip_samples}")
    return _out(np.sqrt(np.mean(a[..., k:] ** 2, axis=-1)))


def peak(x: ArrayLike) -> float | np.ndarray:
    """Peak value max|x| along the last axis."""
    return _out(np.max(np.abs(_signal(x, "x")), axis=-1))


def settling_time(
    t: ArrayLike,
    x: ArrayLike,
    band: float = 0.02,
    reference: float | None = None,
    t0: float = 0.0,
    absolute_band: float | None = None,
) -> float:
    """Settling time of a step response [s, measured from ``t0``].

    Only samples with t >= t0 are considered.  x_final is ``reference`` or the
    mean of the last 10 % of the record; the tolerance is ``absolute_band``
    (units of x) or ``band``·|x_final − x(t0)|, x(t0) being the first sample at
    or after t0.  The result is t_k − t0 for the first sample t_k from which
    |x − x_final| <= tolerance holds for the rest of the record: 0 if always
    inside, ``np.inf`` if the last sample is outside.
    """
    tt, xx = _signal(t, "t"), _signal(x, "x")
    if tt.ndim != 1 or tt.shape != xx.shape:
        raise ValueError(f"t and x must be 1-D of equal length, got shapes {tt.shape} and {xx.shape}")
    if np.any(np.diff(tt) <= 0):
        raise ValueError("t must be strictly increasing")
    t0 = float(t0)
    if not math.isfinite(t0):
        raise ValueError(f"t0 must be finite, got {t0!r}")
    x_final = float(np.mean(xx[-max(1, int(math.ceil(0.1 * xx.size))):])) if reference is None else float(reference)
    sel = tt >= t0
    if not np.any(sel):
        raise ValueError(f"no samples at or after t0={t0:g} (record ends at {tt[-1]:g})")
    tt, xx = tt[sel], xx[sel]
    if absolute_band is not None:
        tol = _nonnegative(absolute_band, "absolute_band")
    else:
        tol = _nonnegative(band, "band") * abs(x_final - xx[0])
    outside = np.flatnonzero(np.abs(xx - x_final) > tol)
    if outside.size == 0:
        return 0.0
    if outside[-1] == xx.size - 1:
        return math.inf
    return float(tt[outside[-1] + 1] - t0)


# --------------------------------------------------------------------------- road holding / damper
def dynamic_tyre_load_ratio(tyre_force_dynamic: ArrayLike, static_load: float) -> np.ndarray:
    """Dynamic tyre load normalised by the static load, F_dyn / F_stat (Savaresi et al. 2010, ch. 2)."""
    return _signal(tyre_force_dynamic, "tyre_force_dynamic") / _positive(static_load, "static_load")


def rms_tyre_load_ratio(tyre_force_dynamic: ArrayLike, static_load: float) -> float | np.ndarray:
    """Road-holding index rms(F_dyn / F_stat) (Savaresi et al. 2010, ch. 2)."""
    return rms(dynamic_tyre_load_ratio(tyre_force_dynamic, static_load))


def lift_off_fraction(contact_force: ArrayLike) -> float | np.ndarray:
    """Fraction of samples with total tyre contact force <= 0 (wheel off the road)."""
    return _out(np.mean(_signal(contact_force, "contact_force") <= 0.0, axis=-1))


def energy_dissipated(force: ArrayLike, relative_velocity: ArrayLike, dt: float) -> float | np.ndarray:
    """Damper energy ∫ F·v dt [J] (trapezoidal); positive for a dissipative force F = c·v, c > 0."""
    f, v = _signal(force, "force"), _signal(relative_velocity, "relative_velocity")
    if f.shape != v.shape:
        raise ValueError(f"force and relative_velocity shapes differ: {f.shape} vs {v.shape}")
    return _out(trapezoid(f * v, dx=_positive(dt, "dt"), axis=-1))


# --------------------------------------------------------------------------- episode summary
def summarize(
    traj: Mapping[str, np.ndarray],
    dt: float,
    static_load: float,
    skip: float = 0.0,
    step_time: float | None = None,
) -> dict[str, float]:
    """Flat dict of episode metrics (keys :data:`SUMMARY_KEYS`) from a recorded trajectory.

    ``traj`` holds equal-length 1-D arrays sampled every ``dt`` s: ``t, z_s, ddz_s,
    travel, tyre_force`` (dynamic, N), ``force`` (MR, N), ``dtravel``, ``voltage``,
    optionally ``contact_force`` and ``reward`` (per control step, summed to
    ``return``).  All metrics but ``return`` use samples with t >= ``skip``; the
    W_k filter runs over the whole record first (ISO 2631-1:1997).
    ``settling_time`` (z_s, 2 % band, from ``step_time``) is NaN without
    ``step_time``; ``return`` is NaN without ``reward``; ``lift_off_fraction`` is
    0 without ``contact_force``.
    """
    missing = [k for k in _REQUIRED_TRAJ_KEYS if k not in traj]
    if missing:
        raise ValueError(f"trajectory is missing required keys: {missing}")
    dt = _positive(dt, "dt")
    static_load = _positive(static_load, "static_load")
    skip = _nonnegative(skip, "skip")
    optional = [k for k in ("contact_force",) if k in traj]
    arr = {k: _signal(traj[k], k) for k in (*_REQUIRED_TRAJ_KEYS, *optional)}
    n = arr["t"].size
    for k, a in arr.items():
        if a.ndim != 1 or a.size != n:
            raise ValueError(f"traj[{k!r}] must be 1-D with {n} samples like 't', got shape {a.shape}")
    t = arr["t"]
    if n > 1 and not np.allclose(np.diff(t), dt, rtol=1e-3, atol=0.0):
        raise ValueError(f"sample spacing of 't' does not match dt={dt:g}")
    mask = t >= skip - 1e-9 * dt
    if not np.any(mask):
        raise ValueError(f"skip={skip:g} s removes all samples (record ends at t={t[-1]:g})")
    a_w = wk_filter(arr["ddz_s"], dt)[mask]
    m = {k: a[mask] for k, a in arr.items()}
    aw_rms = rms(a_w)

    if step_time is None:
        t_settle = math.nan
    else:
        t_settle = settling_time(m["t"], m["z_s"], t0=step_time)
    if "reward" in traj:
        ret = float(np.sum(np.asarray(traj["reward"], dtype=float)))
    else:
        ret = math.nan

    out = {
        "rms_body_displacement": rms(m["z_s"]),
        "peak_body_displacement": peak(m["z_s"]),
        "rms_body_acceleration": rms(m["ddz_s"]),
        "wk_rms_body_acceleration": aw_rms,
        "vdv_body_acceleration": float(np.sum(a_w**4) * dt) ** 0.25,
        "crest_factor": peak(a_w) / aw_rms if aw_rms > 0 else math.nan,
        "rms_travel": rms(m["travel"]),
        "max_travel": peak(m["travel"]),
        "rms_tyre_load_ratio": rms_tyre_load_ratio(m["tyre_force"], static_load),
        "lift_off_fraction": lift_off_fraction(m["contact_force"]) if "contact_force" in m else 0.0,
        "settling_time": t_settle,
        "energy_dissipated": energy_dissipated(m["force"], m["dtravel"], dt),
        "mean_voltage": float(np.mean(m["voltage"])),
        "return": ret,
    }
    return {k: float(out[k]) for k in SUMMARY_KEYS}
