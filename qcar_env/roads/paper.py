"""The paper's road excitations (section 4): sine, step, white noise, sine plus noise.

The paper sets a maximum magnitude of 0.075 m for all of them and sine frequencies of 2.1 and
20.8 Hz. It does not say how its noise was sampled or how fast its step rises; the choices here
are documented parameters:

- ``white_noise``: uniform samples in [-A/2, A/2] (A = 0.075 m gives the paper's range
  -0.0375 ... +0.0375 m) every ``sample_time`` seconds (default 0.02 s), linearly interpolated so
  that r' is finite (piecewise constant).
- ``step``: height h reached from t0 over ``rise_time`` (default 10 ms) with a half-cosine ramp
  r = h (1 - cos(π (t - t0)/τ))/2, so r' stays finite (an ideal Heaviside step would apply an
  impulse c_u h δ(t) through the tyre damping).
- ``sine``: r = A sin(2π f t + φ) from t = 0.
- ``sine_noise``: the sine plus Gaussian samples of standard deviation ``noise_std`` (default
  0.0125 m, so that ±3σ spans the paper's ±0.0375 m) interpolated as for ``white_noise``.
"""

from __future__ import annotations

import math

from numba import njit

from .. import _rng
from .stages import add



_TWO_PI = 2.0 * math.pi


@njit(cache=True, inline="always")
def sine_turns(R, o, t):
    """The phase of the sine at time t in turns: f t + φ/2π."""
    return R[o + 2] * t + R[o + 3] / _TWO_PI


@njit(cache=True, inline="always")
def sine(R, o, t):
    """(r, r') of A sin(2π f t + φ); R[o:] = [code, A, f, φ]. Sine and cosine of the phase in
    turns (``_rng.sincos_turn``, within 1 ulp of libm's of the reduced angle): the kernel's
    road buffer starts from the same values."""
    sn, cs = _rng.sincos_turn(sine_turns(R, o, t))
    return R[o + 1] * sn, R[o + 1] * (_TWO_PI * R[o + 2]) * cs


@njit(cache=True, inline="always")
def step(R, o, t):
    """(r, r') of a half-cosine step; R[o:] = [code, h, t0, rise_time]."""
    tau = t - R[o + 2]
    if tau <= 0.0:
        return 0.0, 0.0
    if tau >= R[o + 3]:
        return R[o + 1], 0.0
    a = math.pi / R[o + 3]
    return 0.5 * R[o + 1] * (1.0 - math.cos(a * tau)), 0.5 * R[o + 1] * a * math.sin(a * tau)


@njit(cache=True, inline="always")
def sample(R, o, j, gaussian):
    """Sample j of a sampled-noise road; R[o:] = [code, scale, sample_time, seed]. Uniform:
    scale (U - 1/2) with U ~ U(0, 1]; Gaussian: scale N(0, 1)."""
    if gaussian:
        return R[o + 1] * _rng.normal(R[o + 3], j)
    return R[o + 1] * (_rng.uniform(R[o + 3], j) - 0.5)


@njit(cache=True, inline="always")
def interpolate(a, b, inv_T, j, t):
    """(r, r') at time t on the segment from sample j (value a) to sample j + 1 (value b);
    inv_T = 1 / sample_time (multiplications: a division costs ~5 of them)."""
    f = t * inv_T - j
    return a + (b - a) * f, (b - a) * inv_T


@njit(cache=True, inline="always")
def segment(t_seg, inv_T):
    """Index of the interpolation segment holding t_seg (inv_T = 1 / sample_time)."""
    return int(math.floor(t_seg * inv_T))


@njit(cache=True, inline="always")
def sampled_noise(R, o, t, t_seg, gaussian):
    """(r, r') of linearly interpolated i.i.d. samples (see ``sample``); R[o:] = [code, scale,
    sample_time, seed]. The interpolation segment is the one holding ``t_seg`` (the middle of
    the current RK4 sub-step), so a sub-step never straddles two slopes when the sample time is
    a multiple of it."""
    inv_T = 1.0 / R[o + 2]
    j = segment(t_seg, inv_T)
    return interpolate(sample(R, o, j, gaussian), sample(R, o, j + 1, gaussian), inv_T, j, t)


# ---- the registry's interface (``registry.COMPONENTS``): evaluate(R, o, t, t_seg) and fills
@njit(cache=True, inline="always")
def sine_at(R, o, t, t_seg):
    return sine(R, o, t)


@njit(cache=True, inline="always")
def step_at(R, o, t, t_seg):
    return step(R, o, t)


@njit(cache=True, inline="always")
def uniform_noise_at(R, o, t, t_seg):
    return sampled_noise(R, o, t, t_seg, False)


@njit(cache=True, inline="always")
def gauss_noise_at(R, o, t, t_seg):
    return sampled_noise(R, o, t, t_seg, True)


@njit(cache=True, inline="always")
def sine_start(amp, f, phase, t, h):
    """Where ``fill_sine``'s rotations start for A sin(2π f t + φ) at sub-steps of length h
    from time t: (A 2π f, sine and cosine of the phase at t and at t + h/2, and of the rotation
    by a whole sub-step), by ``_rng.sincos_turn`` of the phase in turns (``sine``)."""
    aw = amp * (_TWO_PI * f)
    sn, cs = _rng.sincos_turn(f * t + phase / _TWO_PI)
    hs, hc = _rng.sincos_turn(0.5 * f * h)
    fs, fc = _rng.sincos_turn(f * h)
    return aw, sn, cs, sn * hc + cs * hs, cs * hc - sn * hs, fs, fc


@njit(cache=True, inline="always")
def rotate(sn, cs, fs, fc):
    """(sin, cos) of the phase advanced by the angle whose (sin, cos) is (fs, fc)."""
    return sn * fc + cs * fs, cs * fc - sn * fs


@njit(cache=True, inline="always")
def fill_sine(R, o, k, h, n_sub, out, col, stride):
    """``sine`` at the stage times by rotation: sine and cosine at the start of the first
    sub-step and half a sub-step later (``sine_start``), then two independent chains of
    rotations by a whole sub-step, one through the sub-steps' ends, one through their middles
    (half the dependency chain of one rotation per half sub-step; within 1e-15 of direct
    evaluation over a control step: every call starts again from the exact phase).
    ``core.fill_sines`` computes the same values for many sines at once."""
    amp = R[o + 1]
    aw, sn, cs, ms, mc, fs, fc = sine_start(amp, R[o + 2], R[o + 3], k * h, h)
    for j in range(n_sub):
        b = 6 * j * stride + col
        add(out, b, stride, amp * sn, aw * cs)  # start of sub-step j
        add(out, b + 2 * stride, stride, amp * ms, aw * mc)  # its middle
        sn, cs = rotate(sn, cs, fs, fc)
        add(out, b + 4 * stride, stride, amp * sn, aw * cs)  # its end
        ms, mc = rotate(ms, mc, fs, fc)


@njit(cache=True, error_model="numpy")
def fill_sampled(R, o, k, h, n_sub, out, col, stride, gaussian):
    """``sampled_noise`` at the stage times, each sample drawn once per call. Called, not inlined
    (once per env and step, for a sampled-noise road only): its draws inlined into every block
    phase would make a cold compile much longer (docs/performance.md)."""
    inv_T = 1.0 / R[o + 2]
    hh = 0.5 * h
    seg = -2
    a = b = 0.0
    for j in range(n_sub):
        t = (k + j) * h
        tm = t + hh
        s = segment(tm, inv_T)
        if s != seg:
            a = b if s == seg + 1 else sample(R, o, s, gaussian)
            b = sample(R, o, s + 1, gaussian)
            seg = s
        base = 6 * j * stride + col
        r, dr = interpolate(a, b, inv_T, s, t)
        add(out, base, stride, r, dr)
        r, dr = interpolate(a, b, inv_T, s, tm)
        add(out, base + 2 * stride, stride, r, dr)
        r, dr = interpolate(a, b, inv_T, s, t + h)
        add(out, base + 4 * stride, stride, r, dr)


@njit(cache=True, inline="always")
def fill_uniform_noise(R, o, k, h, n_sub, out, col, stride):
    fill_sampled(R, o, k, h, n_sub, out, col, stride, False)


@njit(cache=True, inline="always")
def fill_gauss_noise(R, o, k, h, n_sub, out, col, stride):
    fill_sampled(R, o, k, h, n_sub, out, col, stride, True)
