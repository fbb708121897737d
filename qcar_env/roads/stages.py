"""Road values at the RK4 stage times of a control step, as the road buffer holds them: for
sub-step j of a fill, (r, r') at its start, middle and end in rows 6 j + c (c = r(start),
r'(start), r(mid), r'(mid), r(end), r'(end)) of column ``col``, rows ``stride`` apart."""

from __future__ import annotations

from numba import njit


@njit(cache=True, inline="always")
def add(out, b, stride, r, dr):
    """Add (r, r') to the buffer pair at index b (r) and b + stride (r')."""
    out[b] += r
    out[b + stride] += dr


@njit(cache=True, inline="always")
def fill_with(f, R, o, k, h, n_sub, out, col, stride):
    """Add component f's (r, r') (``f(R, o, t, t_seg)``) at the start, middle and end of sub-steps
    k .. k + n_sub - 1 to ``out``."""
    hh = 0.5 * h
    for j in range(n_sub):
        t = (k + j) * h
        tm = t + hh
        b = 6 * j * stride + col
        r, dr = f(R, o, t, tm)
        add(out, b, stride, r, dr)
        r, dr = f(R, o, tm, tm)
        add(out, b + 2 * stride, stride, r, dr)
        r, dr = f(R, o, t + h, tm)
        add(out, b + 4 * stride, stride, r, dr)
