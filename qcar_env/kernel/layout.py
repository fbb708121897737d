"""The kernel's memory layout: the rows of the batch arrays, the config vector, the outputs and
flags, and the block scratch.

Everything per env lives in one float64 column of a batch array ``W`` (WIDTH, N), one row per
variable (structure of arrays, so that a block of envs is copied and stepped with SIMD code):

    [ state | plant | damper | road | episode | road digest | pending plant | damper | road | episode ]

The signals ``sig`` (N_SIG, N), the outputs ``out`` (N_OUT, N) and the bool flags ``flags``
(N_FLAG + m, N) are laid out the same way; the observations ``obs`` (N, n_obs) as users see them.
"""

from __future__ import annotations

from numba import njit, uintp

from ..roads.core import COMPONENT, PASS_ROWS, ROAD_WIDTH  # noqa: F401  (the road row's layout, for the kernel's users)

# ---- state block
S_ZS, S_ZU, S_DZS, S_DZU, S_D0, S_D1, S_U, S_ZR, S_EROAD, S_EVISC, S_EMR, S_K = range(12)
# constants of the episode, set by init_row: the road filter's pole a, gain g, exp(-a h/2) and
# exp(-a h) (a = 1, g = 0 without a filter), and exp(-eta h/2) of the current driver (0: none)
S_FA, S_FG, S_FE1, S_FE2, S_EH = range(12, 17)
# the ISO 2631-1 W_k filter of the body acceleration (``C_WK``: only when a config uses it): the
# states of its four second-order sections (transposed direct form II, as scipy's sosfilt), its
# latest output a_w, and the episode's sums of a_w^2 and of the squared dynamic tyre load ratio
# (F_t / static load)^2 over every sample (t = 0 and each sub-step's end)
S_WK = 17
N_WK_SECTIONS = 4
S_AW = S_WK + 2 * N_WK_SECTIONS
S_AW2, S_FT2 = S_AW + 1, S_AW + 2
N_STATE = S_FT2 + 1
# ---- plant block (vehicle + core options)
# (P_IMS, P_IMU: 1/m_s and 1/m_u, so that the integrator multiplies instead of dividing)
P_MS, P_MU, P_KS, P_KU, P_CS, P_CU, P_G, P_LIFTOFF, P_STOP, P_KSTOP, P_WIRING, P_ETA, P_IMS, P_IMU = range(14)
N_PLANT = 14
WIRING_RELATIVE = 0
WIRING_SPRUNG = 1
N_DAMPER = 14
# ---- episode block
E_KEY, E_STEP, E_NEEDS_RESET, E_STATUS = range(4)
N_EPISODE = 4
# ---- road digest: constants of the episode's road, set by init_row and read by ``begin_block``
# straight from W (not copied into the block scratch): the filter draws' key (-1 without a
# filter), and a window (t_lo, t_hi) of times outside which the road's other components add
# nothing (``roads.core.fill_window``)
D_FKEY, D_TLO, D_THI = range(3)
N_DIGEST = 3

O_STATE = 0
O_PLANT = O_STATE + N_STATE
O_DAMPER = O_PLANT + N_PLANT
O_ROAD = O_DAMPER + N_DAMPER
O_EPISODE = O_ROAD + ROAD_WIDTH
SPEC_WIDTH = N_PLANT + N_DAMPER + ROAD_WIDTH + N_EPISODE
O_SPEC = O_PLANT
O_DIGEST = O_EPISODE + N_EPISODE
O_PENDING = O_DIGEST + N_DIGEST
WIDTH = O_PENDING + SPEC_WIDTH

# ---- signals (one row per signal, computed at the end of every control step). The step info's
# default keys (config.DEFAULT_INFO_KEYS) come first: the vector env hands out an info's rows as
# views of a prefix of its signal array when they are one (``vector_env``)
SIGNALS: tuple[str, ...] = (
    "z_s", "dz_s", "z_u", "dz_u", "ddz_s", "voltage", "road", "force", "tyre_force", "t", "ddz_u", "travel",
    "dtravel", "contact_force", "droad", "damper_state_0", "damper_state_1", "e_road", "e_visc", "e_mr",
    "e_stored", "voltage_cmd", "a_w", "a_w_rms", "tyre_load_rms",
)
SIG = {name: i for i, name in enumerate(SIGNALS)}
N_SIG = len(SIGNALS)
(G_ZS, G_DZS, G_ZU, G_DZU, G_DDZS, G_VOLT, G_ROAD, G_FORCE, G_TYRE, G_T, G_DDZU, G_TRAVEL, G_DTRAVEL, G_CONTACT,
 G_DROAD, G_D0, G_D1, G_EROAD, G_EVISC, G_EMR, G_ESTORED, G_VCMD, G_AW, G_AWRMS, G_TLRMS) = range(N_SIG)
#: the signals of the W_k filter (zero unless the config runs it, ``C_WK``)
WK_SIGNALS: tuple[str, ...] = ("a_w", "a_w_rms", "tyre_load_rms")

# ---- config vector (shared by the batch)
(C_NSUB, C_H, C_MAXSTEPS, C_VMAX, C_NORMACT, C_WZ, C_ZREF, C_WA, C_AREF, C_WTRAVEL, C_TRAVEL_LIM, C_WVOLT,
 C_AUTORESET, C_NOBS, C_UNIFORM) = range(15)
C_OBS = 16
K_MAX = 32
# (obs index, noise std, low, high), then the W_k filter: on/off, its sections' coefficients
# (b0, b1, b2, a1, a2 each, at the sub-step rate: ``metrics.wk_sos``), and the reward's weights of
# a_w^2 and of the squared dynamic tyre load ratio
C_WK = C_OBS + 4 * K_MAX
C_WK_SOS = C_WK + 1
C_WAW, C_WTYRE, C_TYRE_REF = range(C_WK_SOS + 5 * N_WK_SECTIONS, C_WK_SOS + 5 * N_WK_SECTIONS + 3)
C_WIDTH = C_TYRE_REF + 1
# (the begin phase's road passes use a block's observation scratch, K_MAX rows: ``begin_block``)
assert PASS_ROWS <= K_MAX
AUTORESET_NONE, AUTORESET_NEXT, AUTORESET_SAME = 0, 1, 2

# ---- outputs (one row each)
OUT_REWARD, OUT_TERMINATED, OUT_TRUNCATED, OUT_RESET, OUT_STATUS = range(5)
N_OUT = 5
# ---- the batch step's bool flags ``flags`` (N_FLAG + m, N), one row each: its terminated and
# truncated outputs and the tyre's lift-off (contact force <= 0) at the end of the step, as the
# vector env hands them out, then m rows of True (the masks of the vector env's step info)
FLAG_TERMINATED, FLAG_TRUNCATED, FLAG_LIFT_OFF = range(3)
N_FLAG = 3
STATUS_OK, STATUS_NONFINITE = 0, 1
#: |z_s| + |z_u| [m] or |z_s'| + |z_u'| [m/s] beyond which the integration counts as diverged
DIVERGED = 1.0e4

# ---- the block integrator
#: envs integrated together: the sub-step loop runs over a block of envs held as rows of BLOCK
#: values (structure of arrays, so the compiler vectorises the loop over envs)
BLOCK = 64
#: the row stride of the block scratch (X, RB, OB), in float64s: wider than BLOCK, so that the
#: rows of one env's column fall into different L1 cache sets (at 64, a power of two, they
#: share a few sets and evict each other; docs/performance.md)
ROW = 72
# rows of the block scratch X: the first N_COPY rows mirror W's state, plant and damper rows
# (copied in and out as whole rows), then per-step working rows and the end-of-step signals
X_ZS, X_ZU, X_DZS, X_DZU, X_S0, X_S1, X_U, X_ZR, X_ER, X_EV, X_EM, X_K = (S_ZS, S_ZU, S_DZS, S_DZU, S_D0, S_D1,
                                                                      S_U, S_ZR, S_EROAD, S_EVISC, S_EMR, S_K)
X_FA, X_FG, X_FE1, X_FE2, X_EH = S_FA, S_FG, S_FE1, S_FE2, S_EH
X_WK, X_AW, X_AW2, X_FT2 = S_WK, S_AW, S_AW2, S_FT2
X_P = O_PLANT  # plant parameters
X_D = O_DAMPER  # damper parameters
N_COPY = O_ROAD
# per step: sums of z_s^2 and z_s''^2, commanded voltage, time at the end, episode key and step
# count, finite flag, NEXT_STEP restart flag, sums of a_w^2 and of the squared tyre load ratio
(X_Z2, X_A2, X_V, X_T, X_KEY, X_STEP, X_OK, X_RS, X_AWS, X_FTS) = range(N_COPY, N_COPY + 10)
X_G = N_COPY + 10  # the signals at the end of the step
N_X = X_G + N_SIG
#: road buffer rows per sub-step: (r, r') at its start, middle and end
RB_ROWS = 6
#: row stride of the block's filter draws NZ: one column more than envs, for a column of zeros
NZ_STRIDE = BLOCK + 1


@njit(cache=True, inline="always")
def slot(row, ii):
    """Index of env ii's value in scratch row ``row`` (rows ROW apart; unsigned: no
    negative-index wraparound, which would keep the compiler from vectorising)."""
    return uintp(row * ROW + ii)


@njit(cache=True, inline="always")
def batch_slot(row, n, i):
    """Flat index of env i's value in row ``row`` of a (rows, n) batch array (unsigned, as ``slot``)."""
    return uintp(row * n + i)


__all__ = [name for name in dict(globals()) if name.isupper()] + ["slot", "batch_slot"]
