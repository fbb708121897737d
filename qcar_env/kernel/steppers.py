"""The compiled steps: one per damper specialisation (``dampers.core.VARIANTS``), full or lean,
with per-env or uniform parameters, with or without the W_k filter; serial, parallel (blocks
claimed by numba's threads) or the single env's (``single``). Made on first use and cached on
disk by numba."""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .._atomic import fetch_add
from ..dampers.core import VARIANTS
from .blocks import BatchArrays, begin_block, end_block, flag_block, mark_uniform, scratch
from .integrator import integrate_variant, record_signals
from .layout import *  # noqa: F403  (the row constants)
from .single import make_single
from .wk import wk_coefficients


#: int64s between the block-claim counters of two chunks (``_claimed_blocks``): a cache line each
CLAIM_STRIDE = 8


@njit(cache=True, inline="always")
def _claimed_blocks(W, C, actions, obs, sig, out, flags, final_obs, final_sig, rec, claims, w, n_chunks, nb, n_sub,
                    variant, lean, uniform, wk):
    """Iteration w of the parallel step's loop: unless an earlier iteration found every block
    claimed, the blocks it claims, one at a time (``_atomic.fetch_add`` on the chunk's counter in
    ``claims``), from chunk w, then from the chunks after it in turn, wrapping around. With
    numba's static split of the iterations, a thread's first iteration thus runs through its
    own contiguous range of blocks and goes on into the next thread's, whose remaining blocks
    it shares: a thread that the machine's other load slows down takes fewer blocks, and in
    an even run each thread keeps its own range. Returns the counts of (auto)resets and
    terminations. (The same values whichever thread steps a block.)"""
    n_reset = 0
    n_terminated = 0
    done = n_chunks * CLAIM_STRIDE  # the count of iterations that found every block claimed
    if fetch_add(claims, done, 0) == 0:
        arrays = BatchArrays(W, C, actions, obs, sig, out, final_obs, final_sig)
        s = scratch(n_sub)
        for q in range(n_chunks):
            c = (w + q) % n_chunks
            lo, hi = chunk_blocks(c, nb, n_chunks)
            b = lo + fetch_add(claims, c * CLAIM_STRIDE, 1)
            while b < hi:
                r, t = _blocks(arrays, flags, rec, b, b + 1, variant, lean, uniform, wk, s)
                n_reset += r
                n_terminated += t
                b = lo + fetch_add(claims, c * CLAIM_STRIDE, 1)
        fetch_add(claims, done, 1)
    return n_reset, n_terminated


#: chunks of contiguous blocks in the parallel step: its loop's iterations over numba's threads,
#: each starting at its own chunk (``_claimed_blocks``)
PARALLEL_CHUNKS = 16


@njit(cache=True, inline="always")
def _blocks(a, flags, rec, lo, hi, variant, lean, uniform, wk, s):
    """Blocks lo .. hi - 1 of the batch (block b: envs b BLOCK .. (b + 1) BLOCK - 1): begin, the
    sub-steps (one at a time with their signals in record mode), end, the flags (``flag_block``);
    of the batch arrays ``a`` (``blocks.BatchArrays``), in the block scratch ``s``
    (``blocks.scratch``). C[C_UNIFORM] must be ``uniform`` (``blocks.mark_uniform``). Returns the
    blocks' counts of (auto)resets and terminations."""
    W, C, X, RB, K0 = a.W, a.C, s.X, s.RB, s.K0
    n = W.shape[1]
    n_sub = int(C[C_NSUB])
    h = C[C_H]
    uniform_row = C[C_UNIFORM] != 0.0  # (a run-time value: record_signals is compiled once)
    record = rec.shape[1] == n_sub and n_sub > 0
    n_pass = n_sub if record else 1
    per = 1 if record else n_sub
    WKC = wk_coefficients(C)
    n_reset = 0
    n_terminated = 0
    for b in range(lo, hi):
        b0 = b * BLOCK
        nb = min(BLOCK, n - b0)
        begin_block(a.W, a.C, a.actions, b0, nb, s)
        for q in range(n_pass):
            j0 = q * per
            integrate_variant(X, RB, nb, j0, j0 + per, n_sub, h, variant, lean, uniform, wk, WKC)
            if record:
                record_signals(X, RB, nb, j0, K0, h, b0, rec, uniform_row, wk)
        end_block(a, b0, nb, s.X, s.OB)
        r, t = flag_block(a.sig, a.out, flags, b0, nb)
        n_reset += r
        n_terminated += t
    return n_reset, n_terminated


@njit(cache=True)
def load_actions(src, dst):
    """dst[:] = src: a batch's actions (float32 or float64, (N,)) into the kernel's float64
    buffer. A compiled loop: faster than numpy's casting copy right after a step's kernel call
    (docs/performance.md)."""
    for i in range(dst.shape[0]):
        dst[i] = src[i]


@njit(cache=True, inline="always")
def non_finite(actions):
    """How many of the actions are NaN or infinite."""
    n_bad = 0
    for i in range(actions.shape[0]):
        n_bad += 0 if abs(actions[i]) < math.inf else 1
    return n_bad


@njit(cache=True, inline="always")
def n_blocks(n):
    """Blocks of BLOCK envs in a batch of n."""
    return (n + BLOCK - 1) // BLOCK


@njit(cache=True, inline="always")
def chunk_blocks(w, nb, n_chunks):
    """(lo, hi): chunk w of nb blocks split into n_chunks <= nb contiguous chunks, blocks
    lo .. hi - 1 (none empty, sizes differing by at most one)."""
    return w * nb // n_chunks, (w + 1) * nb // n_chunks


def _make_stepper(variant: int, parallel: bool, lean: bool, uniform: bool, wk: bool = False):
    """The compiled step for one damper specialisation (``dampers.core.VARIANTS``), full or lean,
    with per-env or uniform parameters (``integrate``): serial, or with chunks of blocks spread
    over numba's threads (``prange``). ``variant``, ``lean``, ``uniform`` and ``wk`` (the W_k
    filter) are constants of the closure, so numba compiles only the matching integrator (one
    loop per stepper) and the on-disk cache keys on their values."""
    if parallel:
        @njit(cache=True, parallel=True)
        def step_batch_parallel(W, C, actions, obs, sig, out, flags, final_obs, final_sig, rec):
            """One control step for every env of the batch, its blocks claimed by numba's threads
            (``_claimed_blocks``; see ``step_batch``)."""
            n_bad = non_finite(actions)
            if n_bad > 0:
                return n_bad, 0, 0
            nb = n_blocks(W.shape[1])
            n_chunks = min(PARALLEL_CHUNKS, nb)
            n_sub = int(C[C_NSUB])
            mark_uniform(C, uniform)
            claims = np.zeros((n_chunks + 1) * CLAIM_STRIDE, dtype=np.int64)
            n_reset = 0
            n_terminated = 0
            for w in prange(n_chunks):
                r, t = _claimed_blocks(W, C, actions, obs, sig, out, flags, final_obs, final_sig, rec, claims, w,
                                       n_chunks, nb, n_sub, variant, lean, uniform, wk)
                n_reset += r
                n_terminated += t
            return 0, n_reset, n_terminated

        return step_batch_parallel

    @njit(cache=True)
    def step_batch(W, C, actions, obs, sig, out, flags, final_obs, final_sig, rec):
        """One control step for every env of the batch (sub-steps, action mapping and clipping,
        reward, time limit, autoreset, observation write, flags). Returns (the number of
        non-finite actions, of envs that (auto)reset, of envs that terminated): with non-finite
        actions (n, 0, 0) before anything is written."""
        n_bad = non_finite(actions)
        if n_bad > 0:
            return n_bad, 0, 0
        mark_uniform(C, uniform)
        arrays = BatchArrays(W, C, actions, obs, sig, out, final_obs, final_sig)
        n_reset, n_terminated = _blocks(arrays, flags, rec, 0, n_blocks(W.shape[1]), variant, lean, uniform, wk,
                                        scratch(int(C[C_NSUB])))
        return 0, n_reset, n_terminated

    return step_batch


_STEPPERS: dict[tuple[str, int, bool, bool, bool], object] = {}


def _compiled_step(kind: str, variant: int, lean: bool, uniform: bool, wk: bool = False):
    """The compiled step of ``kind`` ("serial", "parallel" or "single") for a damper
    specialisation, full or lean, with per-env or uniform parameters, made on first use (and
    cached on disk by numba)."""
    key = (kind, int(variant), bool(lean), bool(uniform), bool(wk))
    f = _STEPPERS.get(key)
    if f is None:
        if key[1] not in VARIANTS:
            raise ValueError(f"unknown damper specialisation {variant!r}; valid: {sorted(VARIANTS)}")
        f = _STEPPERS[key] = (make_single(key[1], key[2], key[3], key[4]) if kind == "single"
                              else _make_stepper(key[1], kind == "parallel", key[2], key[3], key[4]))
    return f


def single_stepper(variant: int, lean: bool = False, uniform: bool = False, wk: bool = False):
    """The single env's step for a damper specialisation: ``f(F, a)`` (``single.make_single``)."""
    return _compiled_step("single", variant, lean, uniform, wk)


def single_entry(variant: int, lean: bool = False, uniform: bool = False, wk: bool = False):
    """``single_stepper(variant, lean, uniform)``'s compiled entry point: the same function, called
    without the dispatcher's matching of argument types (docs/performance.md). It checks only the
    array's item size, so it is for ``batch.SingleBatch``'s own workspace; the dispatcher itself
    where numba does not expose the entry point."""
    f = single_stepper(variant, lean, uniform, wk)
    try:
        return f.overloads[f.signatures[0]].entry_point
    except (AttributeError, IndexError, KeyError):
        return f


def stepper(variant: int, parallel: bool = False, lean: bool = False, uniform: bool = False, wk: bool = False):
    """The step kernel for a damper specialisation (``dampers.core.variant``), full or lean
    (``batch.lean``), with per-env or ``uniform`` plant and damper parameters (``batch.uniform``:
    the same in every env and episode), compiled on first use and cached on disk:
    ``f(W, C, actions, obs, sig, out, flags, final_obs, final_sig, rec) -> (n_non_finite, n_reset,
    n_terminated)`` (``_make_stepper``)."""
    return _compiled_step("parallel" if parallel else "serial", variant, lean, uniform, wk)
