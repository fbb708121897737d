"""The compiled physics kernel: the only place where the quarter car (paper eqs. (1)-(2)), the
damper models and the roads are evaluated.

Its modules, in the order a step uses them:

    layout      the rows of the batch arrays W, sig, out, flags, the config vector C and the
                block scratch (structure of arrays: one float64 column per env)
    plant       eqs. (1)-(2) for one env, the stored energy and the signals
    wk          the ISO 2631-1 W_k filter of the body acceleration
    integrator  RK4 over the sub-steps of a control step for a block of envs (SIMD)
    road        a block's road buffer: (r, r') at every RK4 stage time
    episode     an episode's start, the observations and the reward
    blocks      the block phases around the integration: begin (copy in, road) and end (write back)
    steppers    the compiled steps (serial, parallel, single env) and their cache
    single      the single env's workspace: a batch of one in one float64 array
    pointers    arrays without reference counts (numba internals)

A step runs over blocks of BLOCK envs (docs/architecture.md, "How a step runs"): the block's
columns copied into a scratch of rows of BLOCK values (at a stride of ROW), the road buffer, the
sub-steps with the loop over envs innermost (one compiled integrator per damper
specialisation, ``stepper``), the results copied back row by row. A single env is a batch of
one. The pending rows of W hold the next episode (drawn in Python at the previous reset), so that
autoreset happens inside the one compiled call per step.
"""

from __future__ import annotations

from . import layout
from .layout import *  # noqa: F403  (the layout's constants are the kernel's interface)
from .plant import load_ratio, plant_rhs, plant_rhs_of, rhs_at, stored_energy
from .episode import init_row, reset_rows, write_obs
from .integrator import integrator
from .road import road_profile
from .steppers import PARALLEL_CHUNKS, chunk_blocks, load_actions, n_blocks, single_entry, single_stepper, stepper
from .single import F_C, F_OBS, F_OUT, F_SIG, single_obs, single_size, single_views

__all__ = [*layout.__all__, "load_ratio", "plant_rhs", "plant_rhs_of", "rhs_at", "stored_energy", "init_row", "reset_rows",
           "write_obs", "integrator", "road_profile", "PARALLEL_CHUNKS", "chunk_blocks", "load_actions", "n_blocks", "single_entry",
           "single_stepper", "stepper", "F_C", "F_OBS", "F_OUT", "F_SIG", "single_obs", "single_size", "single_views"]
