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

SINE = 1
STEP = 2
UNIFORM_NOISE = 3
GAUSS_NOISE = 4


_TWO_PI = 2.0 * math.pi


@njit(cache=True, inline="always")
def sine_turns(R, o, t):
    """The phase of the sine at time t in turns: f t + φ/2π."""
    return R[o + 2] * t + R[o + 3] / _TWO_PI


@njit(cache=True, inline="always")
def sine(R, o, t):
    """(r, r') of A sin(2π f t + φ); R[o:] = [code, A, f, φ]. Sine and cosine of the phase in
    turns (``_rng._sincos_turn``, within 1 ulp of libm's of the reduced angle): the kernel's
    road buffer starts from the same values."""
    sn, cs = _rng._sincos_turn(sine_turns(R, o, t))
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
