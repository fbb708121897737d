"""ISO 8608:2016 road roughness classes A-H and their two time-domain syntheses.

Displacement PSD  G_d(n) = G_d(n0) (n/n0)^-w,  n0 = 0.1 cycles/m, waviness w = 2, over
0.011 <= n <= 2.83 cycles/m. Class geometric means of G_d(n0) [1e-6 m^3]: A 16, B 64, C 256,
D 1024, E 4096, F 16384, G 65536, H 262144; the class bounds are half and twice the mean.
At vehicle speed V, x = V t and the temporal frequency is f = V n.

- ``sinusoids``: z(x) = Σ a_i cos(2π n_i x + φ_i) over N log-spaced bands of [n_lo, n_hi], each
  amplitude giving the band's exact variance a_i^2/2 = ∫ G_d dn, phases φ_i ~ U(0, 2π) from the
  road's seed (Cebon 1999, "Handbook of vehicle-road interaction", ch. 3).
- ``filtered_noise``: ż_r = -2π n_c V z_r + g w(t), with w white of unit two-sided PSD and
  g = 2π n0 sqrt(G_d(n0) V / 2); one state per road (O(1) memory) integrated exactly over each
  sub-step with w held constant at N(0,1)/sqrt(h). Its one-sided PSD is 2 g^2/((2πf)^2 + a^2)
  = G_d(n0) n0^2 V / (f^2 + (n_c V)^2), i.e. the ISO line above the cut-off n_c. The cut-off
  is n_c = n_lo/2 = 0.0055 cycles/m: at n_c = n_lo the first-order roll-off already halves the
  PSD at n_lo and the band RMS over 0.011-2.83 cycles/m comes out 11 % low; at n_lo/2 it is
  within 4 %. (The often-quoted gain 2π n0 sqrt(G_d(n0) V) doubles the PSD; a cut-off at n0
  makes the PSD near the body mode about 5x too low.) The state starts from its stationary
  distribution, drawn from the road's seed.
"""

from __future__ import annotations

import math

from numba import njit

from .. import _rng


N0 = 0.1
N_LO = 0.011
N_HI = 2.83
#: cut-off of the filtered-noise synthesis [cycles/m] (see above)
N_CUT = N_LO / 2.0
#: geometric-mean G_d(n0) per class [m^3]
CLASS_GD0: dict[str, float] = {c: 16e-6 * 4.0**i for i, c in enumerate("ABCDEFGH")}
BOUND_FACTOR: dict[str, float] = {"mean": 1.0, "lower": 0.5, "upper": 2.0}
#: counter offset for the initial filter state's draw (never reached by sub-step counters)
_INIT_COUNTER = 2**50


@njit(cache=True)
def sinusoids(R, o, t):
    """(r, r') of the sum of sinusoids; R[o:] = [code, Gd0, V, N, n_lo, n_hi, seed]."""
    gd0 = R[o + 1]
    v = R[o + 2]
    n = int(R[o + 3])
    lo = R[o + 4]
    rho = (R[o + 5] / lo) ** (1.0 / n)
    sq = math.sqrt(rho)
    var_k = gd0 * N0 * N0
    r = 0.0
    dr = 0.0
    e0 = lo
    for i in range(n):
        e1 = e0 * rho
        amp = math.sqrt(2.0 * var_k * (1.0 / e0 - 1.0 / e1))
        w = 2.0 * math.pi * e0 * sq * v
        ph = w * t + 2.0 * math.pi * _rng.uniform(R[o + 6], i)
        r += amp * math.cos(ph)
        dr -= amp * w * math.sin(ph)
        e0 = e1
    return r, dr


@njit(cache=True, inline="always")
def filter_gains(R, o):
    """(a, g) of the shaping filter z_r' = -a z_r + g w; R[o:] = [code, Gd0, V, n_c, seed]."""
    return 2.0 * math.pi * R[o + 3] * R[o + 2], 2.0 * math.pi * N0 * math.sqrt(R[o + 1] * R[o + 2] / 2.0)


@njit(cache=True, inline="always")
def filter_noise(R, o, k):
    """w_k sqrt(h): the standard normal draw of sub-step k (w_k = N(0,1)/sqrt(h))."""
    return _rng.normal(filter_key(R, o), k)


@njit(cache=True, inline="always")
def filter_key(R, o):
    """The key of the filter's white-noise draws (``filter_noise``)."""
    return R[o + 4]


@njit(cache=True, inline="always")
def filter_initial(R, o):
    """A draw of the filter state from its stationary distribution N(0, g^2/(2a))."""
    a, g = filter_gains(R, o)
    return g / math.sqrt(2.0 * a) * _rng.normal(filter_key(R, o), _INIT_COUNTER)


@njit(cache=True, inline="always")
def filtered(zr0, a, gw, e):
    """(r, r') at time tau into a sub-step that started at z_r = zr0, with e = exp(-a tau)
    (exact for the constant input g w over the sub-step)."""
    r = zr0 * e + gw / a * (1.0 - e)
    return r, -a * r + gw


@njit(cache=True, inline="always")
def filtered_substep(zr0, a, gw, e_half, e_full):
    """``filtered`` at the start, middle and end of a sub-step of length h that starts at
    z_r = zr0 (e_half = exp(-a h/2), e_full = e_half^2): (r0, r0', r1, r1', r2, r2'); r2 is the
    filter state the next sub-step starts from."""
    r0, d0 = filtered(zr0, a, gw, 1.0)
    r1, d1 = filtered(zr0, a, gw, e_half)
    r2, d2 = filtered(zr0, a, gw, e_full)
    return r0, d0, r1, d1, r2, d2


@njit(cache=True, inline="always")
def sinusoids_at(R, o, t, t_seg):
    """``sinusoids`` as the registry evaluates a component (``registry.COMPONENTS``)."""
    return sinusoids(R, o, t)
