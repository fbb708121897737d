"""The ISO 2631-1 W_k filter of the body acceleration inside the kernel: four second-order
sections (transposed direct form II, as ``scipy.signal.sosfilt``) whose coefficients the config
vector holds (``metrics.wk_sos``) and whose states are rows of the env's state."""

from __future__ import annotations

import math

from numba import njit, uintp

from .layout import C_WK_SOS, G_AW, G_AWRMS, G_TLRMS, N_WK_SECTIONS


@njit(cache=True, inline="always")
def wk_coefficients(C):
    """The W_k filter's section coefficients from the config vector, as values (a tuple of
    N_WK_SECTIONS (b0, b1, b2, a1, a2)): read once, outside a loop over envs."""
    c = C_WK_SOS
    return ((C[c], C[c + 1], C[c + 2], C[c + 3], C[c + 4]), (C[c + 5], C[c + 6], C[c + 7], C[c + 8], C[c + 9]),
            (C[c + 10], C[c + 11], C[c + 12], C[c + 13], C[c + 14]),
            (C[c + 15], C[c + 16], C[c + 17], C[c + 18], C[c + 19]))


@njit(cache=True, inline="always")
def wk_push(coef, S, o, stride, x):
    """One sample x through the W_k filter (``wk_coefficients``) whose section states are
    S[o + q stride], q < 2 N_WK_SECTIONS (transposed direct form II per section, as
    ``scipy.signal.sosfilt``): returns the filtered sample a_w."""
    for q in range(N_WK_SECTIONS):
        b0, b1, b2, a1, a2 = coef[q]
        s1 = uintp(o + 2 * q * stride)
        s2 = uintp(o + (2 * q + 1) * stride)
        y = b0 * x + S[s1]
        S[s1] = b1 * x - a1 * y + S[s2]
        S[s2] = b2 * x - a2 * y
        x = y
    return x


@njit(cache=True, inline="always")
def wk_signals(aw, aw2, ft2, n_samples, out, base, stride):
    """The W_k signals (a_w, its r.m.s. and that of the dynamic tyre load ratio over the episode's
    n_samples samples so far) into ``out[base + g stride]``."""
    out[uintp(base + G_AW * stride)] = aw
    out[uintp(base + G_AWRMS * stride)] = math.sqrt(aw2 / n_samples)
    out[uintp(base + G_TLRMS * stride)] = math.sqrt(ft2 / n_samples)
