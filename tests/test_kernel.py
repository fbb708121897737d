"""The compiled kernel's building blocks against independent references: the counter-based
normal generator against libm and the normal law, the road buffer against ``road_eval`` at the
RK4 stage times, and the SIMD integrator against its scalar (tail) loop."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from numba import njit
from scipy import stats

from qcar_env import _rng, kernel as K, roads
from qcar_env.kernel import blocks, pointers
from qcar_env._fma import fma
from qcar_env.roads import core as road_core, iso8608
from qcar_env.roads.registry import CODES as ROAD_CODES


@njit(cache=True)
def _arith_vs_libm(key, n):
    e_ln = 0.0
    e_sc = 0.0
    for c in range(n):
        u = _rng.uniform(key, c)
        ref = math.log(u)
        e_ln = max(e_ln, abs(_rng._ln_uniform(key, c) - ref) / max(abs(ref), 1e-300))
        s, co = _rng.sincos_turn(u)
        e_sc = max(e_sc, abs(s - math.sin(2.0 * math.pi * u)), abs(co - math.cos(2.0 * math.pi * u)))
    return e_ln, e_sc


@njit(cache=True)
def _normals(key, n):
    out = np.empty(n)
    for c in range(n):
        out[c] = _rng.normal(key, c)
    return out


@njit(cache=True)
def _libm_box_muller(key, n):
    out = np.empty(n)
    for c in range(n):
        p = c >> 1
        rad = math.sqrt(-2.0 * math.log(_rng.uniform(key, 2 * p)))
        th = 2.0 * math.pi * _rng.uniform(key, 2 * p + 1)
        out[c] = rad * (math.cos(th) if c % 2 == 0 else math.sin(th))
    return out


def test_arithmetic_ln_and_sincos_match_libm() -> None:
    """ln, sin and cos of the normal generator are evaluated by arithmetic (so that loops of
    draws vectorise): within a few ulp of libm over 1e6 uniforms."""
    e_ln, e_sc = _arith_vs_libm(123457.0, 1_000_000)
    assert e_ln < 1e-15 and e_sc < 2e-15, (e_ln, e_sc)
    # the same Box-Muller as libm's, to rounding
    np.testing.assert_allclose(_normals(99.0, 20000), _libm_box_muller(99.0, 20000), rtol=0, atol=1e-13)


@njit(cache=True)
def _draws(keys, counters):
    u = np.empty((keys.size, counters.size))
    ln = np.empty_like(u)
    bits = np.empty(u.shape, dtype=np.uint64)
    for i in range(keys.size):
        for m in range(counters.size):
            u[i, m] = _rng.uniform(keys[i], counters[m])
            ln[i, m] = _rng._ln_uniform(keys[i], counters[m])
            bits[i, m] = _rng.mix(keys[i], counters[m])
    return u, ln, bits


def test_draws_equal_a_python_reference() -> None:
    """SplitMix64, the uniform (float(mix >> 11) + 1) 2^-53 and the arithmetic ln, each as the
    docstrings define them, in Python integers and floats (``math.frexp`` for the exponent),
    equal the kernel's draws bit for bit, which convert 64-bit integers through their IEEE bits;
    keys at the ends of [0, 2**53) included."""
    m64 = (1 << 64) - 1

    def mix(key, c):
        z = (key + (c + 1) * 0x9E3779B97F4A7C15) & m64
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & m64
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & m64
        return z ^ (z >> 31)

    def fma(a, b, c):  # a b + c rounded once (exact rationals, then one rounding to float)
        return float(Fraction(a) * Fraction(b) + Fraction(c))

    def ln_uniform(key, c):
        q = (mix(key, c) >> 11) + 1
        m, e2 = math.frexp(float(q))  # q = 2 m 2^(e2 - 1), 2 m in [1, 2)
        y, ef = 2.0 * m, float(e2 - 1) - 53.0
        if y > math.sqrt(2.0):
            y, ef = 0.5 * y, ef + 1.0
        f = y - 1.0
        s = f / (2.0 + f)
        z = s * s
        w = z * z
        t1 = w * fma(w, fma(w, _rng._LG6, _rng._LG4), _rng._LG2)
        t2 = z * fma(w, fma(w, fma(w, _rng._LG7, _rng._LG5), _rng._LG3), _rng._LG1)
        hfsq = 0.5 * f * f
        return ef * _rng._LN2_HI - ((hfsq - (s * (hfsq + (t2 + t1)) + ef * _rng._LN2_LO)) - f)

    keys = np.array([0, 1, 2**53 - 1, 2**52, 2**52 - 1, 123456789] + list(range(7, 2**53, 2**53 // 40)),
                    dtype=np.int64)
    counters = np.array([0, 1, 2, 3, 999, 2**31, 2**40 + 5], dtype=np.int64)
    u, ln, bits = _draws(keys.astype(np.float64), counters)
    for i, key in enumerate(keys.tolist()):
        for m, c in enumerate(counters.tolist()):
            assert int(bits[i, m]) == mix(key, c)
            assert u[i, m] == ((mix(key, c) >> 11) + 1) * 2.0**-53
            assert ln[i, m] == ln_uniform(key, c), (key, c)
    # the conversions at their range's ends: q = 1 and q = 2**53 (the largest mix >> 11, plus one)
    assert _rng._exact_float(np.uint64(2**53)) == 2.0**53 and _rng._exact_float(np.uint64(1)) == 1.0
    assert _rng._exact_float(np.uint64(2**53 - 1)) == float(2**53 - 1)


@njit(cache=True)
def _fmas(a, b, c):
    out = np.empty_like(a)
    for i in range(a.size):  # a loop that compiles to SIMD code, with a scalar remainder
        out[i] = fma(a[i], b[i], c[i])
    return out


def test_fma_rounds_once() -> None:
    """``_fma.fma`` (the kernel's written-out fused multiply-adds) is a b + c rounded once, in
    the SIMD body and the scalar remainder of a loop alike: exact rationals rounded to float,
    and unlike the twice-rounded a * b + c on most of these operands."""
    rng = np.random.default_rng(7)
    a, b = rng.uniform(-2.0, 2.0, 1003), rng.uniform(-2.0, 2.0, 1003)
    c = -a * b + rng.uniform(-1e-12, 1e-12, 1003)  # cancellation: the product's rounding shows
    got = _fmas(a, b, c)
    ref = [float(Fraction(x) * Fraction(y) + Fraction(z)) for x, y, z in zip(a.tolist(), b.tolist(), c.tolist())]
    assert got.tolist() == ref
    assert np.count_nonzero(got != a * b + c) > 900


def test_normal_draws_follow_the_normal_law() -> None:
    z = _normals(2024.0, 400_000)
    assert abs(z.mean()) < 0.01 and abs(z.var() - 1.0) < 0.01
    assert stats.kstest(z, "norm").pvalue > 1e-3
    assert abs(stats.kurtosis(z)) < 0.05
    assert abs(np.corrcoef(z[0::2], z[1::2])[0, 1]) < 0.01  # the two outputs of a pair


ROADS = ["flat", "paper_sine_2.1", "paper_step", "paper_noise", "paper_sine_noise", "iso_C",
         {"kind": "iso8608", "class": "B", "method": "sinusoids"},
         {"kind": "bump", "height": 0.08, "length": 0.6, "speed": 10.0, "position": 0.05,
          "base": {"class": "B"}}]


@pytest.mark.parametrize("road", ROADS, ids=str)
def test_road_buffer_equals_road_eval_at_the_stage_times(road) -> None:
    """``roads.core.fill`` (what the integrator reads) against ``road_eval`` at the start,
    middle and end of every sub-step, with the filter advanced as the kernel advances it."""
    R = roads.pack(roads.resolve(road, np.random.default_rng(5)))
    h, n_sub, stride, col = 1e-3, 10, 4, 2
    zr = road_core.initial_filter_state(R)
    a, g = road_core.filter_gains(R)
    e_half = math.exp(-a * 0.5 * h)
    for step in range(30):
        k = step * n_sub
        noise = np.zeros(n_sub * stride)
        road_core.fill_noise(np.array([road_core.noise_key(R)]), np.array([k]), 1, n_sub, noise[col:], stride,
                             np.empty(2 * road_core.NOISE_LANES))
        out = np.zeros(6 * n_sub * stride)
        zr_end = road_core.fill(R, k, zr, h, n_sub, out, col, stride, noise, col)
        for j in range(n_sub):
            t = (k + j) * h
            gw = road_core.filter_input(R, g, k + j, 1.0 / math.sqrt(h))
            ref = [road_core.road_eval(R, t, zr, a, gw, 1.0, t + 0.5 * h),
                   road_core.road_eval(R, t + 0.5 * h, zr, a, gw, e_half, t + 0.5 * h),
                   road_core.road_eval(R, t + h, zr, a, gw, e_half * e_half, t + 0.5 * h)]
            got = out[(6 * j + np.arange(6)) * stride + col].reshape(3, 2)
            np.testing.assert_allclose(got, np.array(ref), rtol=1e-12, atol=1e-15)
            zr = iso8608.filtered(zr, a, gw, e_half * e_half)[0] if road_core.filter_index(R) >= 0 else zr
        assert zr_end == pytest.approx(zr, rel=1e-12, abs=1e-18)
        zr = zr_end


def test_road_eval_sums_its_two_components() -> None:
    """A road of two components (a sine and sampled Gaussian noise) evaluates to the sum of the
    two alone, each read at its own offset of the road row (``road_eval`` passes the offsets to
    its per-component dispatch at run time)."""
    rng = np.random.default_rng(3)
    both = roads.resolve("paper_sine_noise", rng)
    R = roads.pack(both)
    sine, noise = (R.copy() for _ in range(2))
    sine[road_core.COMPONENT:] = 0.0  # the first component alone (code 0: none)
    noise[:road_core.COMPONENT] = 0.0  # the second alone
    nonzero = np.zeros(2, dtype=int)
    for t in np.linspace(0.0, 3.0, 61):
        r, dr = road_core.road_eval(R, t, 0.0, 1.0, 0.0, 1.0, t)
        r1, d1 = road_core.road_eval(sine, t, 0.0, 1.0, 0.0, 1.0, t)
        r2, d2 = road_core.road_eval(noise, t, 0.0, 1.0, 0.0, 1.0, t)
        assert r == r1 + r2 and dr == d1 + d2
        nonzero += (r1 != 0.0, r2 != 0.0)
    assert (nonzero >= 55).all(), nonzero  # both components contribute


@pytest.mark.parametrize("damper", ["passive", "bouc_wen", "dahl", "spencer"])
def test_simd_body_equals_scalar_tail(damper) -> None:
    """The integrator's loop over a block of envs compiles to SIMD code with a scalar loop for
    the remainder: env i of a batch of BLOCK + 3 gives bit-identical results to the same env
    alone (a batch of one, scalar code), whatever its place in the block. (The full loop, as
    ``simulate`` runs it; the lean loop equals it, below.)"""
    from qcar_env.batch import Batch, draw_episode
    from qcar_env.config import EnvConfig

    cfg = EnvConfig.from_dict(damper=damper, road="iso_C")
    n = K.BLOCK + 3
    big = Batch(cfg, n, energies=True)
    rows = [draw_episode(cfg, np.random.default_rng(i))[0] for i in range(n)]
    for i, row in enumerate(rows):
        big.set_spec(i, row)
    big.reset()
    actions = np.random.default_rng(0).uniform(0, cfg.voltage_max, (20, n))
    for a in actions:
        big.step(a)
    for i in (0, 5, K.BLOCK - 1, K.BLOCK + 2):
        one = Batch(cfg, 1, energies=True)
        one.set_spec(0, rows[i])
        one.reset()
        for a in actions:
            one.step(a[i:i + 1].copy())
        assert np.array_equal(one.sig[:, 0], big.sig[:, i]) and np.array_equal(one.obs[0], big.obs[i])
        assert np.array_equal(one.out[:, 0], big.out[:, i])


def _same_specs(cfg, seed, *batches) -> None:
    """Give the batches the same episode specs, drawn env by env from ``seed``, and start them."""
    from qcar_env.batch import draw_episode

    rng = np.random.default_rng(seed)
    for i in range(batches[0].num_envs):
        row = draw_episode(cfg, rng)[0]
        for b in batches:
            b.set_spec(i, row)
    for b in batches:
        b.reset()


@pytest.mark.parametrize("damper", ["bouc_wen", "dahl"])
def test_lean_loop_equals_full_loop(damper) -> None:
    """The lean loop (``batch.lean``: a plain plant, no energy integrals) gives every other
    signal, the observations and the rewards of the full loop bit for bit, in the SIMD body and
    the scalar tail; the full loop integrates the energies."""
    from qcar_env.batch import Batch
    from qcar_env.config import EnvConfig

    cfg = EnvConfig.from_dict(damper=damper)  # the default road mixture
    n = K.BLOCK + 3
    lean, full = Batch(cfg, n), Batch(cfg, n, energies=True)
    assert lean.lean and not full.lean
    _same_specs(cfg, 1, lean, full)
    energy = [K.SIG[k] for k in ("e_road", "e_visc", "e_mr")]
    other = [j for j in range(K.N_SIG) if j not in energy]
    for a in np.random.default_rng(0).uniform(-0.5, cfg.voltage_max + 0.5, (30, n)):
        lean.step(a)
        full.step(a)
        assert np.array_equal(lean.sig[other], full.sig[other]) and np.array_equal(lean.obs, full.obs)
        assert np.array_equal(lean.out, full.out)  # rewards, flags
        assert not lean.sig[energy].any()
    moved = full.sig[K.SIG["z_s"]] != 0.0  # not on a flat road at rest
    assert moved.sum() > n // 2 and np.all(full.sig[K.SIG["e_road"]][moved] != 0.0)


# (two cases: each compiles integrators of its own; the default env's lean loop, and Spencer's
# full loop in the simulation API's record mode, every sub-step's signals)
@pytest.mark.parametrize(("damper", "energies", "record"), [("bouc_wen", False, False), ("spencer", True, True)],
                         ids=["bouc_wen-lean-step", "spencer-full-record"])
def test_uniform_parameters_equal_per_env_parameters(damper, energies, record) -> None:
    """A batch whose envs share their plant and damper parameters (``batch.uniform``) runs an
    integrator that reads them once per block: every signal, observation, reward and flag (and
    in record mode every sub-step's signals) equals the per-env integrator's bit for bit, in the
    SIMD body and the scalar tail, for the lean and the full loop."""
    from qcar_env.batch import Batch
    from qcar_env.config import EnvConfig

    cfg = EnvConfig.from_dict(damper=damper)  # the default road mixture
    n = K.BLOCK + 3
    uni, per = (Batch(cfg, n, record=record, energies=energies) for _ in range(2))
    assert uni.uniform and uni.lean == (not energies)
    per.uniform = False  # the same specs through the per-env integrator
    per._kernel = per.stepper()
    assert per._kernel is not uni._kernel
    _same_specs(cfg, 2, uni, per)
    for a in np.random.default_rng(0).uniform(0.0, cfg.voltage_max, (25, n)):
        uni.step(a)
        per.step(a)
        assert np.array_equal(uni.sig, per.sig) and np.array_equal(uni.obs, per.obs)
        assert np.array_equal(uni.out, per.out) and np.array_equal(uni.rec, per.rec)
    assert np.array_equal(uni.W, per.W) and (not record or uni.rec[:, -1].any())


@pytest.mark.parametrize("parallel", [False, True], ids=["serial", "parallel"])
def test_step_flags_counts_and_non_finite_actions(parallel) -> None:
    """The step's bool flags are its terminated and truncated outputs and the tyre's lift-off
    (contact force <= 0), then rows of True; it returns the counts of the envs that reset and
    that terminated; with a non-finite action it writes nothing and names the envs."""
    from qcar_env.batch import Batch, draw_episode
    from qcar_env.config import EnvConfig

    # an explicit RK4 step of 0.1 s is unstable for the wheel mode: envs diverge at different
    # times (the road mixture), the others are truncated at 30 steps; NEXT_STEP restarts both
    cfg = EnvConfig.from_dict(control_dt=0.1, sim_dt=0.1, episode_seconds=3.0)
    n = K.BLOCK + 5
    b = Batch(cfg, n, K.AUTORESET_NEXT, masks=2)
    if parallel:
        b._kernel = b.stepper(parallel=True)
    rng = np.random.default_rng(4)
    for i in range(n):
        b.set_spec(i, draw_episode(cfg, rng)[0])
        b.set_spec(i, draw_episode(cfg, rng)[0], pending=True)
    b.reset()
    total_reset = total_terminated = lifted = 0
    for k, a in enumerate(np.random.default_rng(5).uniform(0.0, cfg.voltage_max, (70, n))):
        if k in (3, 40):
            bad = a.copy()
            bad[[1, n - 1]] = [np.nan, -np.inf]
            W, sig, out, flags = b.W.copy(), b.sig.copy(), b.out.copy(), b.flags.copy()
            with pytest.raises(ValueError, match=rf"env\(s\) \[1, {n - 1}\]"):
                b.step(bad)
            assert np.array_equal(b.W, W) and np.array_equal(b.out, out) and np.array_equal(b.flags, flags)
            assert np.array_equal(b.sig, sig, equal_nan=True)
        n_reset, n_terminated = b.step(a)
        terminated = b.flags[K.FLAG_TERMINATED]
        assert np.array_equal(terminated, b.out[K.OUT_TERMINATED] != 0.0)
        assert np.array_equal(b.flags[K.FLAG_TRUNCATED], b.out[K.OUT_TRUNCATED] != 0.0)
        assert np.array_equal(b.flags[K.FLAG_LIFT_OFF], b.sig[K.G_CONTACT] <= 0.0)
        assert b.flags.shape == (K.N_FLAG + 2, n) and b.flags[K.N_FLAG:].all()
        assert n_reset == np.count_nonzero(b.out[K.OUT_RESET]) and n_terminated == np.count_nonzero(terminated)
        total_reset += n_reset
        total_terminated += n_terminated
        lifted += np.count_nonzero(b.flags[K.FLAG_LIFT_OFF])
    assert 0 < total_terminated < total_reset and lifted > 0  # some diverged, the others truncated


def test_uniform_only_without_parameter_randomisation() -> None:
    """``batch.uniform``: vehicle or damper randomisation gives every env its own parameters, and
    a uniform batch refuses a spec with other plant or damper rows than the config's (its
    integrator would read the first env's for all); road randomisation keeps it uniform."""
    from qcar_env.batch import Batch, draw_episode, uniform
    from qcar_env.config import EnvConfig

    assert uniform(EnvConfig()) and uniform(EnvConfig.from_dict(road="iso_C"))
    for group, key in (("vehicle", "m_s"), ("damper", "c0a")):
        cfg = EnvConfig.from_dict(randomize={group: {key: {"uniform": [0.8, 1.2]}}})
        assert not uniform(cfg) and not Batch(cfg, 2).uniform
    cfg = EnvConfig()
    b = Batch(cfg, 2)
    row = draw_episode(cfg, np.random.default_rng(0))[0]
    b.set_spec(0, row)
    other = draw_episode(EnvConfig.from_dict(vehicle={"m_s": 300.0}), np.random.default_rng(0))[0]
    with pytest.raises(ValueError, match="plant and damper rows"):
        b.set_spec(1, other)
    assert not b.W[K.O_SPEC:K.O_SPEC + K.SPEC_WIDTH, 1].any()  # nothing written


def test_lean_only_for_a_plain_plant_without_energies() -> None:
    """``batch.lean``: the lean loop leaves out the sprung wiring, the end stops, tyre lift-off
    and the energy integrals, so a config with any of them, or reporting an energy, runs the
    full loop whatever is asked."""
    from qcar_env.batch import lean
    from qcar_env.config import EnvConfig

    assert lean(EnvConfig()) and lean(EnvConfig(info_keys=("z_s", "e_stored", "tyre_lift_off")))
    assert not lean(EnvConfig(), energies=True) and lean(EnvConfig(info_keys="all"), energies=False)
    for kw in ({"info_keys": "all"}, {"info_keys": ["e_visc"]}, {"vehicle": "passenger"},
               {"vehicle": {"bump_stop_travel": 0.05}}, {"vehicle": {"tyre_lift_off": True}},
               {"damper_input": "sprung"}):
        cfg = EnvConfig.from_dict(**kw)
        assert not lean(cfg), kw
        if "info_keys" not in kw:
            assert not lean(cfg, energies=False), kw


@pytest.mark.parametrize("k0", [0, 7, 40])
@pytest.mark.parametrize("n_sub", [10, 7, 20])
@pytest.mark.parametrize("n", [9, 5, 1])
def test_fill_noise_pairs_equal_single_draws(k0, n_sub, n) -> None:
    """``fill_noise`` takes both outputs of one Box-Muller pair when the counters allow it (even
    start, even n_sub), over the roads or, for fewer than NOISE_LANES roads, over each road's
    pairs (20 sub-steps: more pairs than one pass): the draws are exactly ``_rng.normal`` of
    each counter in every case, and no other element of ``noise`` is written."""
    stride = 12
    keys = np.array([3.0, 11.0, 2.0**40, 12345.0, 8.0, 1.0, 77.0, 2.0**52, 5.0])[:n]
    ks = k0 + n_sub * np.arange(n, dtype=np.int64)
    noise = np.full(n_sub * stride, np.nan)
    work = keys.copy()
    road_core.fill_noise(work, ks, n, n_sub, noise, stride, np.empty(2 * road_core.NOISE_LANES))
    ref = np.array([[_normals(keys[i], int(ks[i]) + n_sub)[ks[i] + j] for i in range(n)] for j in range(n_sub)])
    assert np.array_equal(noise.reshape(n_sub, stride)[:, :n], ref)
    assert np.isnan(noise.reshape(n_sub, stride)[:, n:]).all()
    # the keys were converted in place (no allocation per call): to their integers, or for pairs
    # to SplitMix64's state of each road's first counter, k + (c + 1) golden mod 2^64
    golden, m64 = 0x9E3779B97F4A7C15, (1 << 64) - 1
    paired = n_sub % 2 == 0 and k0 % 2 == 0
    expect = [(int(k) + (int(c) + 1) * golden) & m64 if paired else int(k) for k, c in zip(keys, ks)]
    assert work.view(np.uint64).tolist() == expect



def test_fill_noise_refuses_a_short_scratch() -> None:
    with pytest.raises(ValueError, match="scratch"):
        road_core.fill_noise(np.array([3.0]), np.array([0]), 1, 10, np.zeros(10), 1, np.empty(road_core.NOISE_LANES))

def test_obstacle_window_test_is_exact() -> None:
    """The road buffer skips a haversine obstacle over a control step when
    ``obstacles.zero_between`` says it is zero there: it is then zero at every stage time."""
    from qcar_env.roads import obstacles

    rng = np.random.default_rng(3)
    h, n_sub = 1e-3, 10
    skipped = 0
    for _ in range(300):
        spec = {"kind": "bump", "height": 0.05, "length": float(rng.uniform(0.3, 2.0)),
                "speed": float(rng.uniform(2.0, 20.0)), "position": float(rng.uniform(0.0, 3.0))}
        R = roads.pack(roads.resolve(spec))
        for k in range(0, 4000, 10 * n_sub):
            if obstacles.zero_between(R, 0, k * h, (k + n_sub - 1) * h + h):
                skipped += 1
                for j in range(n_sub):
                    t = (k + j) * h
                    for tt in (t, t + 0.5 * h, t + h):
                        assert obstacles.haversine(R, 0, tt) == (0.0, 0.0)
    assert skipped > 1000


def test_fill_window_covers_every_nonzero_fill() -> None:
    """The kernel fills a road per env only in control steps that overlap the road digest's
    window (``roads.core.fill_window``): outside it ``fill_at`` adds nothing, for every road
    kind, obstacles placed at random and exactly on sub-step boundaries, and with a
    filtered-noise base (left out of the per-env fill). The window is tight for obstacles: most
    steps inside it do add something, and most of an episode lies outside it."""
    rng = np.random.default_rng(11)
    h, n_sub = 1e-3, 10
    specs = [{"kind": k} for k in roads.KINDS if k not in ("bump", "pothole", "speed_hump")]
    for _ in range(120):
        v = float(rng.uniform(2.0, 20.0))
        x0 = float(rng.uniform(0.0, 3.0)) if rng.random() < 0.5 else v * int(rng.integers(0, 300)) * h
        spec = {"kind": str(rng.choice(["bump", "pothole", "speed_hump"])), "speed": v, "position": x0,
                "length": float(rng.uniform(0.3, 4.0))}
        if rng.random() < 0.3:
            spec["base"] = {"class": "A"}
        specs.append(spec)
    noise = np.zeros(n_sub)
    outside = inside = inside_nonzero = 0
    for spec in specs:
        R = roads.pack(roads.resolve(spec, np.random.default_rng(2)))
        t_lo, t_hi = road_core.fill_window(R)
        obstacle = spec["kind"] in ("bump", "pothole", "speed_hump")
        if spec["kind"] in ("flat", "iso8608") and spec.get("method", "filtered_noise") == "filtered_noise":
            assert (t_lo, t_hi) == (math.inf, -math.inf)
        for k in range(0, 4000, n_sub):
            out = np.zeros(6 * n_sub)
            road_core.fill_at(R, 0, k, 0.0, h, n_sub, out, 0, 1, noise, 0, True)
            if not (k * h + n_sub * h > t_lo and k * h < t_hi):
                outside += obstacle
                assert not out.any(), (spec, k)
            elif obstacle:
                inside += 1
                inside_nonzero += bool(out.any())
    assert outside > 5 * inside and inside_nonzero >= 0.9 * inside > 0


@pytest.mark.parametrize("autoreset", ["next_step", "same_step"])
def test_road_digest_holds_the_filter_key_and_window(autoreset) -> None:
    """The road digest the step reads instead of the road rows (written by ``init_row``) holds
    every env's filter key (-1 without a filter) and ``fill_window``: after a reset and after
    the autoresets of short episodes on roads drawn from the default mixture."""
    from gymnasium.vector import AutoresetMode

    from qcar_env.vector_env import QuarterCarMRVectorEnv

    mode = AutoresetMode.NEXT_STEP if autoreset == "next_step" else AutoresetMode.SAME_STEP
    env = QuarterCarMRVectorEnv(num_envs=70, episode_seconds=0.05, autoreset_mode=mode)
    env.reset(seed=9)

    def check() -> int:
        W = env.batch.W
        n_filter = 0
        for i in range(env.num_envs):
            R = W[K.O_ROAD:K.O_ROAD + roads.ROAD_WIDTH, i].copy()
            fi = road_core.filter_index(R)
            key = iso8608.filter_key(R, fi) if fi >= 0 else -1.0
            assert W[K.O_DIGEST + K.D_FKEY, i] == key
            assert (W[K.O_DIGEST + K.D_TLO, i], W[K.O_DIGEST + K.D_THI, i]) == road_core.fill_window(R)
            n_filter += fi >= 0
        return n_filter

    assert 0 < check() < env.num_envs
    keys = env.batch.W[K.O_DIGEST + K.D_FKEY].copy()
    for _ in range(12):
        env.step(np.full((env.num_envs, 1), 2.0))
    assert 0 < check() < env.num_envs
    assert (env.batch.W[K.O_DIGEST + K.D_FKEY] != keys).sum() > env.num_envs // 4  # new episodes' roads


def test_mixture_value_draws_equal_numpy() -> None:
    """Mixture and randomisation values are drawn as lo + (hi - lo) u from one double (uniform,
    and log_uniform in the log), and choices by ``integers``: the values and generator states of
    numpy's ``Generator.uniform`` and ``integers``."""
    from qcar_env.roads.mixture import draw_value

    a, b = np.random.default_rng(8), np.random.default_rng(8)
    for lo, hi in [(0.0, 1.0), (10, 30), (-3.5, 0.25), (0.002, 0.03), (math.log(0.5), math.log(20.8))]:
        for _ in range(2000):
            assert draw_value({"uniform": [lo, hi]}, a) == b.uniform(lo, hi)
            if lo > 0:
                assert draw_value({"log_uniform": [lo, hi]}, a) == math.exp(b.uniform(math.log(lo), math.log(hi)))
            assert draw_value({"choice": ["A", lo, hi]}, a) == ["A", lo, hi][b.integers(3)]
    assert a.random() == b.random()


def test_draw_key_equals_numpy_integers() -> None:
    """``_rng.draw_key`` gives the key and generator state of ``rng.integers(0, 2**53)``,
    interleaved with draws that use numpy's buffered 32-bit outputs."""
    a, b = np.random.default_rng(12), np.random.default_rng(12)
    keys = set()
    for i in range(20000):
        if i % 3 == 0:
            assert a.integers(7) == b.integers(7)  # 32-bit draws (buffered halves)
        if i % 5 == 0:
            assert a.random() == b.random()
        k = _rng.draw_key(a)
        assert k == b.integers(0, 2**53) and type(k) is int
        keys.add(k)
    assert len(keys) == 20000 and max(keys) < 2**53
    assert a.bit_generator.state == b.bit_generator.state


#: a mixture with choices, a base drawn sometimes, a pothole without base and a flat road
MIXTURE_CUSTOM = {"bump": {"weight": 1, "height": {"uniform": [0.03, 0.1]},
                           "base": {"probability": 0.3, "class": {"choice": ["A", "B", "C"]},
                                    "speed": {"log_uniform": [5, 30]}}},
                  "iso8608": {"weight": 2, "class": {"choice": ["B", "C"]}, "speed": 12.0,
                              "method": {"choice": ["sinusoids", "filtered_noise"]}},
                  "pothole": {"weight": 0.5, "base": None}, "flat": {"weight": 0.25}}


def test_mixture_sampler_draws_as_numpy() -> None:
    """``MixtureSampler`` (and ``EnvConfig.road_sampler``) draws what the documented rule gives
    with numpy's own calls: the kind by ``rng.choice(n, p=weights / sum)``, then each key in
    order (``uniform``, ``exp`` of a uniform log, ``choice`` by ``integers``; a base when
    ``rng.uniform() < probability``), then ``resolve``'s seeds."""
    from qcar_env.config import EnvConfig

    def reference(mixture, rng):
        kinds = list(mixture)
        w = np.array([float(mixture[k]["weight"]) for k in kinds])
        kind = kinds[rng.choice(len(kinds), p=w / w.sum())]
        spec = {"kind": kind}

        def value(v):
            if isinstance(v, dict):
                (dist, arg), = v.items()
                if dist == "uniform":
                    return rng.uniform(arg[0], arg[1])
                if dist == "log_uniform":
                    return math.exp(rng.uniform(math.log(arg[0]), math.log(arg[1])))
                return arg[rng.integers(len(arg))]
            return v

        for key, v in mixture[kind].items():
            if key == "weight" or (key == "base" and v is None):
                continue
            if key == "base":
                base = dict(v)
                if rng.uniform() < base.pop("probability", 1.0):
                    spec["base"] = {"kind": "iso8608", **{k: value(bv) for k, bv in base.items()}}
            else:
                spec[key] = value(v)
        return roads.resolve(spec, rng)

    for mixture in (EnvConfig().road_mixture, MIXTURE_CUSTOM):
        sampler = EnvConfig.from_dict(road_mixture=mixture).road_sampler
        a, b, c = np.random.default_rng(5), np.random.default_rng(5), np.random.default_rng(5)
        kinds = set()
        for _ in range(1500):
            spec = sampler(a)
            assert spec == reference(mixture, b) == roads.sample_mixture(mixture, c)
            kinds.add(spec["kind"])
        assert kinds == set(mixture)
        assert a.bit_generator.state == b.bit_generator.state == c.bit_generator.state


def test_pcg64_draws_equal_numpy() -> None:
    """The compiled PCG64 draws on a packed state (``_pcg64``) give the values, and leave the
    state, of numpy's ``Generator.random``, ``integers(n)`` (its buffered 32-bit halves
    included) and ``_rng.draw_key``, interleaved, for generators seeded in several ways."""
    from qcar_env import _pcg64

    @njit
    def run(S, script, out):
        for j in range(script.size):
            op = script[j]
            if op == 0:
                out[j] = _pcg64.random(S, 0)
            elif op == 1:
                out[j] = _pcg64.draw_key(S, 0)
            else:
                out[j] = _pcg64.integers(S, 0, op - 1)

    ns = [1, 2, 3, 7, 1000, 2**31 + 5, 2**32]
    for seed in (0, 1, 2**63 + 12345, 987654321987654321):
        rng = np.random.default_rng(seed)
        script = rng.choice(np.array([0, 1] + [n + 1 for n in ns]), size=6000)
        a = np.random.default_rng(seed + 1)
        a.integers(5)  # a state with a buffered 32-bit half
        S = np.array([_pcg64.pack_state(a)], dtype=np.uint64)
        out = np.empty(script.size)
        run(S, script, out)
        ref = [a.random() if op == 0 else _rng.draw_key(a) if op == 1 else a.integers(op - 1) for op in script]
        assert out.tolist() == [float(x) for x in ref]
        assert tuple(int(x) for x in S[0]) == _pcg64.pack_state(a)
        assert _pcg64.unpack_state(S[0].tolist(), np.random.default_rng()).bit_generator.state == a.bit_generator.state


MIXTURE_EDGES = {
    "iso8608": {"weight": 1, "class": {"choice": ["A", "H"]}, "speed": {"choice": [5, 7.5]},
                "method": {"choice": ["sinusoids", "filtered_noise"]}, "n_waves": {"choice": [3, 50]}, "bound": "upper"},
    "bump": {"weight": 1, "base": {"probability": 0.5, "class": "B", "speed": {"uniform": [3.0, 4.0]}},
             "speed": {"log_uniform": [2.0, 9.0]}},
    "pothole": {"weight": 0.0},
    "white_noise": {"weight": 1, "seed": 17},
    "sine_noise": {"weight": 1, "seed": {"choice": [1, 2, 3]}, "phase": {"uniform": [0, 1]}},
    "speed_hump": {"base": {"probability": 1.0, "seed": 5}, "weight": 1},
    "step": {"weight": 0.2, "t0": {"choice": [1, 2]}},
    "flat": {"weight": 0.5},
}


def test_mixture_program_draws_as_the_sampler() -> None:
    """``MixtureProgram.draw`` (compiled, many generators at once) gives the resolved specs
    (equal and of the same types) and kernel keys that ``MixtureSampler`` then
    ``_rng.draw_key`` give per generator, and leaves every generator in the same state: for
    the default mixture, ``MIXTURE_CUSTOM`` and one with the edge cases (numeric
    and name choices, seeds given or chosen, bases always, sometimes and never drawn, a zero
    weight, the base's key first); and ``rows`` packs the kernel's road rows of those specs bit
    for bit as ``roads.pack`` does."""
    from qcar_env import _pcg64
    from qcar_env.config import EnvConfig

    for mixture in (EnvConfig().road_mixture, MIXTURE_CUSTOM, MIXTURE_EDGES):
        sampler = EnvConfig.from_dict(road_mixture=mixture).road_sampler
        prog = roads.MixtureProgram(sampler)
        gens = [np.random.default_rng([7, i]) for i in range(400)]
        S = np.array([_pcg64.pack_state(g) for g in gens], dtype=np.uint64)
        kinds = set()
        for _ in range(4):
            idx = np.arange(0, 400, 1 + _ % 2)
            values, keys = prog.draw(S, idx)
            specs = prog.specs(values)
            assert prog.rows(values).tobytes() == np.array([roads.pack(s) for s in specs]).tobytes()
            for m, i in enumerate(idx.tolist()):
                ref = sampler(gens[i])
                assert specs[m] == ref and repr(specs[m]) == repr(ref)
                assert keys[m] == _rng.draw_key(gens[i])
                kinds.add(ref["kind"])
            assert [tuple(int(x) for x in row) for row in S] == [_pcg64.pack_state(g) for g in gens]
        assert kinds == {k for k, e in mixture.items() if e["weight"] > 0}


def test_mixture_program_rows_trace_pack_or_fall_back_to_it() -> None:
    """``MixtureProgram.rows``: a kind whose rows trace (``components`` with its drawn values
    as placeholders) gets one template per combination of its discrete values (the pothole:
    its base absent, or present with each class), and its rows are packed in compiled code; a
    kind whose row needs a drawn value in arithmetic (a drawn ``gd0`` goes through ``float``)
    has none and is packed from its specs; the rows of both are ``roads.pack``'s."""
    from qcar_env import _pcg64
    from qcar_env.config import EnvConfig
    from qcar_env.roads import mixture_program

    mixture = {"iso8608": {"weight": 1, "gd0": {"uniform": [1e-6, 2e-6]}, "method": {"choice": ["sinusoids", "filtered_noise"]}},
               "pothole": {"weight": 1, "height": {"uniform": [0.03, 0.08]},
                           "base": {"probability": 0.5, "class": {"choice": ["A", "B"]}}}}
    prog = roads.MixtureProgram(EnvConfig.from_dict(road_mixture=mixture).road_sampler)
    assert prog.row_first.tolist() == [-1, 0] and prog.row_const.shape == (4, roads.ROAD_WIDTH)
    # code, -height (the drawn height: slot 1, times -1), length, speed, position
    assert np.all(prog.row_const[:, 0] == ROAD_CODES['haversine']) and np.all(prog.row_slot[:, 0] == -1)
    assert np.all(prog.row_slot[:, 1] == 1) and np.all(prog.row_scale[:, 1] == -1.0)
    assert prog.row_const[0, 8:].tolist() == [0.0] * 8  # no base: no second component
    S = np.array([_pcg64.pack_state(np.random.default_rng([11, i])) for i in range(600)], dtype=np.uint64)
    values, _ = prog.draw(S, np.arange(600))
    specs = prog.specs(values)
    assert {s["kind"] for s in specs} == {"iso8608", "pothole"} and {"base" in s for s in specs} == {True, False}
    assert prog.rows(values).tobytes() == np.array([roads.pack(s) for s in specs]).tobytes()
    with pytest.raises(TypeError):
        float(mixture_program._Drawn(3))
    with pytest.raises(TypeError):
        2.0 * (3.0 * mixture_program._Drawn(3))  # one product only: two would round differently


def test_draw_episode_without_row_makes_the_same_draws() -> None:
    """``draw_episode(row=False)`` (the vector env's re-draw of a consumed pending spec for its
    reset info) returns the same info and leaves the generator where the full draw does, with
    parameter randomisation and a pickled config alike; the config's sampler is made again by
    ``replace``."""
    import pickle
    from dataclasses import replace

    from qcar_env.batch import draw_episode
    from qcar_env.config import EnvConfig

    cfg = EnvConfig.from_dict(randomize={"vehicle": {"m_s": {"uniform": [0.8, 1.2]}},
                                         "damper": {"alpha_b": {"log_uniform": [0.9, 1.1]}}})
    other = pickle.loads(pickle.dumps(cfg))
    a, b = np.random.default_rng(21), np.random.default_rng(21)
    for _ in range(300):
        row, info = draw_episode(cfg, a)
        none, info_b = draw_episode(other, b, row=False)
        assert none is None and info_b == info and row.shape == (K.SPEC_WIDTH,)
        assert a.bit_generator.state == b.bit_generator.state
    flat = replace(cfg, road_mixture={"flat": {"weight": 1.0}})
    assert {flat.road_sampler(a)["kind"] for _ in range(20)} == {"flat"}
    assert len({cfg.road_sampler(a)["kind"] for _ in range(200)}) > 5  # the original keeps its mixture


#: sampled noise with sample times shorter than a control step (more than two segments in a
#: step: per env) and longer (at most two: the SIMD pass), with sines and filtered noise
_SAMPLED_MIXTURE = {
    "white_noise": {"weight": 0.35, "amplitude": {"uniform": [0.01, 0.07]},
                    "sample_time": {"choice": [0.002, 0.0045, 0.0105, 0.02, 0.05]}},
    "sine_noise": {"weight": 0.35, "frequency": {"log_uniform": [0.5, 20.8]},
                   "sample_time": {"choice": [0.003, 0.007, 0.01, 0.02, 0.033]}},
    "sine": {"weight": 0.15, "frequency": {"log_uniform": [0.5, 20.8]}},
    "iso8608": {"weight": 0.15, "class": "C"},
}


@pytest.mark.parametrize("mixture", [None, _SAMPLED_MIXTURE], ids=["default", "sampled"])
def test_block_road_buffer_equals_fill_per_env(mixture) -> None:
    """The kernel's road buffer for a block of envs with mixed roads (filtered-noise components,
    sines and sampled noise over at most two segments in SIMD passes over the block, the others
    per env, obstacles skipped where zero) equals ``roads.core.fill`` of each env's road row with
    its own draws, bit for bit, and advances each filter state the same way."""
    from qcar_env.vector_env import QuarterCarMRVectorEnv

    n_envs = K.BLOCK + 5
    env = QuarterCarMRVectorEnv(num_envs=n_envs, **({} if mixture is None else {"road_mixture": mixture}))
    env.reset(seed=11)
    b = env.batch
    rng = np.random.default_rng(0)
    n_sub, h = env.config.n_substeps, env.config.sim_dt
    kinds = set()
    spans = set()
    for _ in range(40):  # steps into the episodes, so that obstacles and steps are reached
        env.step(rng.uniform(0, 5, (n_envs, 1)))
    for b0 in (0, K.BLOCK):
        nb = min(K.BLOCK, n_envs - b0)
        s = blocks.scratch(n_sub)
        X, RB = s.X, s.RB
        blocks.begin_block(b.W, b.C, np.ones(n_envs), b0, nb, s)
        for ii in range(nb):
            i = b0 + ii
            R = b.W[K.O_ROAD:K.O_ROAD + road_core.ROAD_WIDTH, i].copy()
            kinds.update(int(R[o]) for o in (0, road_core.COMPONENT))
            for o in (0, road_core.COMPONENT):
                if int(R[o]) in (ROAD_CODES['uniform_noise'], ROAD_CODES['gauss_noise']):
                    spans.add(bool(road_core.sampled_spans_two(R, o, int(b.W[K.S_K, i]), h, n_sub)[0]))
            k = int(b.W[K.S_K, i])
            noise = np.zeros(n_sub)
            road_core.fill_noise(np.array([road_core.noise_key(R)]), np.array([k]), 1, n_sub, noise, 1,
                                 np.empty(2 * road_core.NOISE_LANES))
            out = np.zeros(6 * n_sub)
            zr = road_core.fill(R, k, b.W[K.S_ZR, i], h, n_sub, out, 0, 1, noise, 0)
            np.testing.assert_array_equal(RB.reshape(-1, K.ROW)[:6 * n_sub, ii], out)
            assert X[K.X_ZR * K.ROW + ii] == zr
    if mixture is None:
        assert len(kinds) >= 6  # filtered noise, sine, step, sampled noise, obstacles, none
    else:  # sine, both sampled noises, filtered noise, none; both paths of the sampled noise
        assert kinds == {0, ROAD_CODES['sine'], ROAD_CODES['uniform_noise'], ROAD_CODES['gauss_noise'], ROAD_CODES['iso_filtered']}
        assert spans == {True, False}


@njit
def _flat_copy(A):
    v = pointers.flat(A)
    out = np.empty(v.size)
    for k in range(v.size):
        out[k] = v[k]
    return out


@pytest.mark.parametrize("shape", [(5, 3), (4, 1), (1, 6)])
def test_flat_rows_are_the_c_order_values_and_refuse_other_layouts(shape) -> None:
    """``kernel.pointers.flat`` (begin's and end's flat view of W, sig and out, without numba's reshape)
    reads a C-contiguous array in C order, and refuses an array whose rows are not contiguous."""
    A = np.arange(np.prod(shape), dtype=np.float64).reshape(shape) * 0.5
    assert np.array_equal(_flat_copy(A), A.ravel())
    if shape[0] > 1 and shape[1] > 1:
        with pytest.raises(ValueError, match="C-contiguous"):
            _flat_copy(np.asfortranarray(A))
        with pytest.raises(ValueError, match="C-contiguous"):
            _flat_copy(np.zeros((shape[0], 2 * shape[1]))[:, ::2])
