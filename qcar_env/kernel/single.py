"""The single env's workspace and step: a batch of one, its observation row (float32) and its
block scratch in one float64 array F, so that a step of the single env is one compiled call with
one array argument (numba unboxes each array argument) and no allocation."""

from __future__ import annotations

import numpy as np
from numba import carray, njit, uintp

from .blocks import BatchArrays, Scratch, begin_block, end_block, mark_uniform
from .integrator import integrate_variant
from .layout import *  # noqa: F403  (the row constants)
from .pointers import as_f32_pointer, unowned
from .wk import wk_coefficients

# the workspace's parts, in float64s from its start. The outputs and then the signals are
# adjacent: one ``struct`` unpacking reads the reward, the flags and the signals an info needs
# (``batch.SingleBatch.values``)
F_W = 0
F_C = F_W + WIDTH
F_OUT = F_C + C_WIDTH
F_SIG = F_OUT + N_OUT
F_FSIG = F_SIG + N_SIG
F_ACT = F_FSIG + N_SIG
F_OBS = F_ACT + 1  # the observation row: up to K_MAX float32 in K_MAX // 2 float64
F_X = F_OBS + K_MAX // 2
F_RR = F_X + N_X * ROW
F_KEY = F_RR + ROAD_WIDTH * BLOCK
F_OB = F_KEY + BLOCK
F_INT = F_OB + K_MAX * ROW  # K0, KF, NC: 3 BLOCK int64
F_RB = F_INT + 3 * BLOCK  # then RB (RB_ROWS n_sub ROW), NZ (n_sub NZ_STRIDE), FILL and PASS (BLOCK int64
# each) and SM (BLOCK uint64): the rows the step reads most keep their places relative to each other


def single_size(n_sub: int) -> int:
    """Length of the single env's workspace for n_sub sub-steps per control step."""
    return F_RB + RB_ROWS * n_sub * ROW + n_sub * NZ_STRIDE + 3 * BLOCK


@njit(cache=True, inline="always")
def _views_of(F, part):
    """The workspace layout: the batch arrays (W, C, actions, sig, out, final_sig) and the block
    scratch (``blocks.Scratch``) made of ``part(F, start, shape)``, the C-ordered array of the
    given shape at F[start:]."""
    n_sub = int(F[F_C + C_NSUB])
    ints = part(F, F_INT, (3 * BLOCK,)).view(np.int64)
    nz0 = F_RB + RB_ROWS * n_sub * ROW
    more = part(F, nz0 + n_sub * NZ_STRIDE, (3 * BLOCK,)).view(np.int64)
    arrays = (part(F, F_W, (WIDTH, 1)), part(F, F_C, (C_WIDTH,)), part(F, F_ACT, (1,)), part(F, F_SIG, (N_SIG, 1)),
              part(F, F_OUT, (N_OUT, 1)), part(F, F_FSIG, (N_SIG, 1)))
    s = Scratch(part(F, F_X, (N_X * ROW,)), part(F, F_RB, (RB_ROWS * n_sub * ROW,)), part(F, F_RR, (ROAD_WIDTH * BLOCK,)),
                ints[0:BLOCK], ints[BLOCK:2 * BLOCK], ints[2 * BLOCK:3 * BLOCK], more[0:BLOCK], more[BLOCK:2 * BLOCK],
                part(F, nz0, (n_sub * NZ_STRIDE,)), part(F, F_KEY, (BLOCK,)),
                part(F, nz0 + n_sub * NZ_STRIDE + 2 * BLOCK, (BLOCK,)).view(np.uint64), part(F, F_OB, (K_MAX * ROW,)))
    return arrays, s


@njit(cache=True, inline="always")
def _slice(F, start, shape):
    size = 1
    for m in shape:
        size *= m
    return F[start:start + size].reshape(shape)


@njit(cache=True, inline="always")
def _obs_row(F, n_obs):
    """The single env's observation row in workspace F (F_OBS: n_obs float32, shape (1, n_obs)),
    without a reference count (``unowned``)."""
    return carray(as_f32_pointer(uintp(F.ctypes.data) + uintp(8 * F_OBS)), (1, n_obs))


def single_obs(F: np.ndarray, n_obs: int) -> np.ndarray:
    """The observation row of workspace F as a numpy view, (1, n_obs) float32."""
    return F[F_OBS:F_OBS + K_MAX // 2].view(np.float32)[:n_obs].reshape(1, n_obs)


@njit(cache=True, inline="always")
def single_views(F):
    """The batch arrays (W, C, actions, sig, out, final_sig) and the block scratch of workspace F
    as views (``_views_of``: the one definition of the layout, with ``F_OBS`` for the observation
    row, ``_obs_row`` and ``single_obs``)."""
    return _views_of(F, _slice)


def make_single(variant: int, lean: bool, uniform: bool, wk: bool = False):
    """The single env's compiled step for one damper specialisation, full or lean, with per-env
    or uniform parameters (see ``steppers.stepper``)."""

    # the signature admits contiguous arrays only: the views are made from F's address
    @njit("void(float64[::1], float64)", cache=True, error_model="numpy")
    def step_single(F, a):
        """One control step of the single env held in workspace F (``single_size``) with action a:
        the batch kernel's blocks for a batch of one, on views of the workspace without reference
        counts (``unowned``), the observation row included (``_obs_row``)."""
        n_sub = int(F[F_C + C_NSUB]) if F.shape[0] > F_RB else -1
        n_obs = int(F[F_C + C_NOBS]) if n_sub > 0 else 0
        if n_sub < 1 or F.shape[0] != F_RB + RB_ROWS * n_sub * ROW + n_sub * NZ_STRIDE + 3 * BLOCK or not 0 < n_obs <= K_MAX:
            raise ValueError("not a single env's workspace (kernel.single_size)")
        obs = _obs_row(F, n_obs)
        (W, C, actions, sig, out, final_sig), s = _views_of(F, unowned)
        actions[0] = a
        mark_uniform(C, uniform)
        arrays = BatchArrays(W, C, actions, obs, sig, out, obs, final_sig)
        # the serial step's loop over blocks for the one block of a batch of one. begin and end
        # get the literal block (b0, nb) = (0, 1), which numba compiles as constants (their loops
        # fold; two more compilations, shared by all variants); the integrator gets run-time
        # values (nb = obs.shape[0] = 1, j0 = nb - 1 = 0), so that it is the batch's own loop
        begin_block(W, C, actions, 0, 1, s)
        nb = obs.shape[0]
        integrate_variant(s.X, s.RB, nb, nb - 1, n_sub, n_sub, C[C_H], variant, lean, uniform, wk, wk_coefficients(C))
        end_block(arrays, 0, 1, s.X, s.OB)

    return step_single