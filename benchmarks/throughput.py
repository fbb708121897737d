#!/usr/bin/env python
"""Throughput of QuarterCarMR-v0 against references measured in the same run.

    python benchmarks/throughput.py            # full run (a few minutes on 2 cores)
    python benchmarks/throughput.py --quick    # fewer steps, same sections
    python benchmarks/throughput.py --only a,c --json out.json

Every figure is env-steps/s after a warm-up. In (a), (b), (c) and (e) the sides of a ratio are
timed in interleaved rounds (one repetition of each per round: 5 rounds in (a), 7 in (b), 3 in
(c), 5 per N in (e)); a rate is the median over the rounds and a ratio the median of the rounds'
ratios, so that a change of load on a shared machine hits both sides alike.

Sections:

(a) the single env via ``gym.make`` against CartPole-v1 via ``gym.make``        target >= 3x
    (with a no-op env through the same wrappers, the ceiling of any env, and ``import qcar_env``
    time in a fresh interpreter, target < 1 s)
(b) the vector env at N = 4096 (default env: Bouc-Wen, 10 RK4 sub-steps, road mixture,
    random voltages), serial and ``parallel=True``, against gymnasium's CartPoleVectorEnv
    at N = 4096; also the bare kernel call, to show what the Python side costs  target >= 0.5x
(c) SB3 PPO rollout collection (``collect_rollouts``, MlpPolicy on CPU) with ``SB3VecEnv`` at
    N = 64 against ``DummyVecEnv`` of 64 single envs (and both VecEnvs stepped without a policy)
                                                                                target >= 2x
(d) memory: RSS growth per env of the vector env at N = 65536 after reset and 10 steps,
    read from /proc/self/statm in a fresh subprocess                            target <= 2 KB/env
(e) scaling: N = 1, 16, 256, 4096, 65536, serial and parallel, with CartPoleVectorEnv; a plot
    goes to docs/performance_scaling.png
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import gymnasium as gym  # noqa: E402

import qcar_env  # noqa: E402,F401  (registers QuarterCarMR-v0)

REPS = 3


def _interleaved(runs: dict, reps: int = REPS) -> dict[str, list[float]]:
    """Rates of several ``run()`` functions (each returns (env_steps, seconds)) in rounds, one repetition of
    each per round, so that a load change on the machine hits every side of a ratio alike."""
    rates: dict[str, list[float]] = {name: [] for name in runs}
    for _ in range(reps):
        for name, run in runs.items():
            n, s = run()
            rates[name].append(n / s)
    return rates


def _ratio(rates: dict[str, list[float]], ours: str, ref: str) -> float:
    """The median over rounds of ours / ref, each round's two rates measured side by side."""
    return statistics.median(a / b for a, b in zip(rates[ours], rates[ref]))


def _fmt(rate: float) -> str:
    if rate >= 1e6:
        return f"{rate / 1e6:.2f} M"
    if rate >= 1e3:
        return f"{rate / 1e3:.1f} k"
    return f"{rate:.0f}"


def _verdict(ratio: float, target: float, higher: bool = True) -> str:
    ok = ratio >= target if higher else ratio <= target
    return f"{'met' if ok else 'NOT met'} (target {'>=' if higher else '<='} {target:g})"


def _loadavg() -> str:
    try:
        return " ".join(open("/proc/loadavg").read().split()[:3])
    except OSError:
        return "?"


def machine() -> dict:
    model = "unknown"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import numba
    import stable_baselines3
    import torch

    return {"nproc": os.cpu_count(), "loadavg_at_start": _loadavg(), "affinity": len(os.sched_getaffinity(0)),
            "cpu": model,
            "python": platform.python_version(), "numpy": np.__version__, "numba": numba.__version__,
            "numba_threads": numba.get_num_threads(), "gymnasium": gym.__version__,
            "stable_baselines3": stable_baselines3.__version__, "torch": torch.__version__,
            "torch_threads": torch.get_num_threads()}


# ----------------------------------------------------------------------------- (a)


def single_env(steps: int) -> dict:
    def runner(env_id: str, actions, **kwargs):
        env = gym.make(env_id, **kwargs)
        env.reset(seed=0)
        for a in actions[:200]:  # warm-up (compiles nothing new: the kernel cache is on disk)
            _, _, te, tr, _ = env.step(a)
            if te or tr:
                env.reset()

        def run():
            t = time.perf_counter()
            for a in actions:
                _, _, te, tr, _ = env.step(a)
                if te or tr:
                    env.reset()
            return len(actions), time.perf_counter() - t

        return run

    rng = np.random.default_rng(0)
    volts = [np.array([v], dtype=np.float32) for v in rng.uniform(0.0, 5.0, steps)]
    cart = [int(a) for a in rng.integers(0, 2, steps)]
    # the ceiling set by gym.make's wrappers alone: an env whose step does nothing
    if "NoOp-bench-v0" not in gym.registry:
        gym.register("NoOp-bench-v0", entry_point=_NoOpEnv, max_episode_steps=1000)
    rates = _interleaved({"qcar": runner("QuarterCarMR-v0", volts), "cartpole": runner("CartPole-v1", cart),
                          "qcar_no_info": runner("QuarterCarMR-v0", volts, info_keys=()),
                          "qcar_all_info": runner("QuarterCarMR-v0", volts, info_keys="all"),
                          "noop": runner("NoOp-bench-v0", volts)}, reps=5)
    med = {k: statistics.median(v) for k, v in rates.items()}
    return {"qcar": med["qcar"], "cartpole": med["cartpole"], "ratio": _ratio(rates, "qcar", "cartpole"),
            "qcar_no_info": med["qcar_no_info"], "no_info_ratio": _ratio(rates, "qcar_no_info", "cartpole"),
            "qcar_all_info": med["qcar_all_info"], "all_info_ratio": _ratio(rates, "qcar_all_info", "cartpole"),
            "noop": med["noop"], "noop_ratio": _ratio(rates, "noop", "cartpole"), "import_s": import_time()}


class _NoOpEnv(gym.Env):
    """Returns a constant observation: what any env costs through gym.make's wrappers."""

    observation_space = gym.spaces.Box(-1.0, 1.0, (8,), np.float32)
    action_space = gym.spaces.Box(0.0, 5.0, (1,), np.float32)
    _obs = np.zeros(8, np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return self._obs.copy(), {}

    def step(self, action):
        return self._obs.copy(), 0.0, False, False, {}


def import_time(reps: int = 3) -> float:
    """Median wall time of ``import qcar_env`` in a fresh interpreter [s]."""
    code = "import time; t = time.perf_counter(); import qcar_env; print(time.perf_counter() - t)"
    runs = [float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                                 check=True).stdout) for _ in range(reps)]
    return statistics.median(runs)


# ----------------------------------------------------------------------------- (b) / (e)


def vector_runners(n: int, steps: int, parallel: bool):
    """(run of ``venv.step``, run of the bare kernel call on the same batch, the env) for
    ``_interleaved``."""
    from qcar_env.vector_env import QuarterCarMRVectorEnv

    venv = QuarterCarMRVectorEnv(num_envs=n, parallel=parallel, max_episode_steps=1000)
    venv.reset(seed=0)
    rng = np.random.default_rng(1)
    actions = rng.uniform(0.0, 5.0, (min(steps, 64), n, 1)).astype(np.float32)
    venv.step(actions[0])
    b = venv.batch
    m = len(actions)
    act64 = actions.reshape(m, n).astype(np.float64)
    kernel = venv._kernel

    def run_env():
        t = time.perf_counter()
        for k in range(steps):
            venv.step(actions[k % m])
        return n * steps, time.perf_counter() - t

    def run_kernel():
        t = time.perf_counter()
        for k in range(steps):
            kernel(b.W, b.C, act64[k % m], b.obs, b.sig, b.out, b.flags, b.final_obs, b.final_sig, b.rec)
        return n * steps, time.perf_counter() - t

    return run_env, run_kernel, venv


def cartpole_vector_runner(n: int, steps: int):
    venv = gym.make_vec("CartPole-v1", num_envs=n, vectorization_mode="vector_entry_point")
    venv.reset(seed=0)
    rng = np.random.default_rng(1)
    actions = rng.integers(0, 2, (min(steps, 64), n))
    venv.step(actions[0])
    m = len(actions)

    def run():
        t = time.perf_counter()
        for k in range(steps):
            venv.step(actions[k % m])
        return n * steps, time.perf_counter() - t

    return run


def episode_runner(n: int, episode_steps: int = 1000):
    """A run of ``parallel=True`` over a whole episode from reset, through the step after the
    time limit: the NEXT_STEP autoreset of all n envs and the refill of their pending episodes
    included (the cost the steps within an episode leave out; all envs start together and have
    the same time limit, so they all reset in the same step). Each run resets first (untimed),
    with a new seed."""
    from qcar_env.vector_env import QuarterCarMRVectorEnv

    venv = QuarterCarMRVectorEnv(num_envs=n, parallel=True, max_episode_steps=episode_steps)
    actions = np.random.default_rng(1).uniform(0.0, 5.0, (64, n, 1)).astype(np.float32)
    seeds = iter(range(10**6))

    def run():
        venv.reset(seed=next(seeds))
        t = time.perf_counter()
        for k in range(episode_steps + 1):
            venv.step(actions[k % 64])
        return n * (episode_steps + 1), time.perf_counter() - t

    return run, venv


def vector_env(steps: int, episode_steps: int = 1000, episode_reps: int = 3) -> dict:
    n = 4096
    serial, serial_kernel, v1 = vector_runners(n, steps, parallel=False)
    par, par_kernel, v2 = vector_runners(n, steps, parallel=True)
    # the reference at as many env-steps per repetition as ours
    rates = _interleaved({"cartpole_vector": cartpole_vector_runner(n, steps), "serial": serial,
                          "serial_kernel_only": serial_kernel, "parallel": par, "parallel_kernel_only": par_kernel},
                         reps=7)
    v1.close()
    v2.close()
    med = {k: statistics.median(v) for k, v in rates.items()}
    # whole episodes in rounds of their own, each against as many env-steps of the reference
    episode, v3 = episode_runner(n, episode_steps)
    whole = _interleaved({"episode": episode, "cartpole_vector": cartpole_vector_runner(n, episode_steps + 1)},
                         reps=episode_reps)
    v3.close()
    return {"n": n, **med, "ratio_serial": _ratio(rates, "serial", "cartpole_vector"),
            "ratio_parallel": _ratio(rates, "parallel", "cartpole_vector"),
            "python_share_serial": 1.0 - _ratio(rates, "serial", "serial_kernel_only"),
            "python_share_parallel": 1.0 - _ratio(rates, "parallel", "parallel_kernel_only"),
            "parallel_whole_episode": statistics.median(whole["episode"]),
            "ratio_parallel_whole_episode": _ratio(whole, "episode", "cartpole_vector")}


def scaling(sizes: list[int], budget: int, reps: int = 5) -> list[dict]:
    """Serial, parallel and CartPoleVectorEnv rates for each N, in interleaved rounds (medians;
    the ratios are medians of the rounds' ratios)."""
    rows = []
    for n in sizes:
        steps = int(min(2000, max(4, budget // n)))
        serial, _, v1 = vector_runners(n, steps, False)
        par, _, v2 = vector_runners(n, steps, True)
        cart = cartpole_vector_runner(n, int(min(4000, max(10, 20 * budget // n))))
        rates = _interleaved({"serial": serial, "parallel": par, "cartpole_vector": cart}, reps=reps)
        v1.close()
        v2.close()
        row = {"n": n, "steps": steps, **{k: statistics.median(v) for k, v in rates.items()},
               "ratio_serial": _ratio(rates, "serial", "cartpole_vector"),
               "ratio_parallel": _ratio(rates, "parallel", "cartpole_vector")}
        print(f"  N={n:>6}: serial {_fmt(row['serial'])}, parallel {_fmt(row['parallel'])}, "
              f"CartPoleVectorEnv {_fmt(row['cartpole_vector'])} steps/s", flush=True)
        rows.append(row)
    return rows


def plot_scaling(rows: list[dict], path: Path) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 4.2))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ns = [r["n"] for r in rows]
    ax.loglog(ns, [r["serial"] for r in rows], "o-", label="QuarterCarMRVectorEnv, serial")
    ax.loglog(ns, [r["parallel"] for r in rows], "s-",
              label="QuarterCarMRVectorEnv, parallel=True (serial below 256)")
    ax.loglog(ns, [r["cartpole_vector"] for r in rows], "^--", label="CartPoleVectorEnv (reference)")
    ax.set_xlabel("number of envs N")
    ax.set_ylabel("env-steps per second")
    ax.set_title("QuarterCarMR-v0 (Bouc-Wen, 10 RK4 sub-steps) vector throughput")
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


# ----------------------------------------------------------------------------- (c)


def sb3_rollouts(n_steps: int, n: int = 64, torch_threads: int = 1) -> dict:
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv

    from qcar_env.sb3 import SB3VecEnv, make_sb3_vec_env

    if torch_threads > 0:
        torch.set_num_threads(torch_threads)
    kwargs = {"normalized_action": True}

    def ours():
        return make_sb3_vec_env(n, **kwargs)

    def ours_lean():  # the adapter's step infos without signals (reset_infos stay complete)
        return SB3VecEnv(gym.make_vec("QuarterCarMR-v0", num_envs=n, **kwargs), info_keys=())

    def dummy():
        return DummyVecEnv([lambda: gym.make("QuarterCarMR-v0", **kwargs) for _ in range(n)])

    def rollout_runner(make):
        venv = make()
        model = PPO("MlpPolicy", venv, n_steps=n_steps, batch_size=n_steps * n, seed=0, device="cpu")
        _, callback = model._setup_learn(10**9, None)
        callback.on_training_start(locals(), globals())
        model.collect_rollouts(model.env, callback, model.rollout_buffer, n_rollout_steps=n_steps)  # warm-up

        def run():
            t = time.perf_counter()
            model.collect_rollouts(model.env, callback, model.rollout_buffer, n_rollout_steps=n_steps)
            return n * n_steps, time.perf_counter() - t

        return run

    def step_runner(make):
        venv = make()
        venv.seed(0)
        venv.reset()
        acts = np.random.default_rng(0).uniform(-1, 1, (n_steps, n, 1)).astype(np.float32)

        def run():
            t = time.perf_counter()
            for a in acts:
                venv.step(a)
            return n * n_steps, time.perf_counter() - t

        return run

    ppo = _interleaved({"ours": rollout_runner(ours), "dummy": rollout_runner(dummy), "lean": rollout_runner(ours_lean)})
    st = _interleaved({"ours": step_runner(ours), "dummy": step_runner(dummy), "lean": step_runner(ours_lean)})
    med = {f"ppo_{k}": statistics.median(v) for k, v in ppo.items()} | {f"step_{k}": statistics.median(v)
                                                                          for k, v in st.items()}
    return {"n": n, "n_steps": n_steps, "torch_threads": torch.get_num_threads(), "ppo_adapter": med["ppo_ours"],
            "ppo_dummy": med["ppo_dummy"], "ratio": _ratio(ppo, "ours", "dummy"),
            "ppo_adapter_no_infos": med["ppo_lean"], "ratio_no_infos": _ratio(ppo, "lean", "dummy"),
            "step_adapter": med["step_ours"], "step_dummy": med["step_dummy"], "step_ratio": _ratio(st, "ours", "dummy"),
            "step_adapter_no_infos": med["step_lean"]}


# ----------------------------------------------------------------------------- (d)


def _rss() -> int:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def memory_child(n: int) -> dict:
    from qcar_env.vector_env import QuarterCarMRVectorEnv

    warm = QuarterCarMRVectorEnv(num_envs=2)
    warm.reset(seed=0)
    warm.step(np.ones((2, 1)))
    del warm
    r0 = _rss()
    venv = QuarterCarMRVectorEnv(num_envs=n, max_episode_steps=1000)
    venv.reset(seed=0)
    r_reset = _rss()
    actions = np.random.default_rng(0).uniform(0.0, 5.0, (n, 1))
    for _ in range(10):
        venv.step(actions)
    r_steps = _rss()
    b = venv.batch
    arrays = sum(a.nbytes for a in (b.W, b.C, b.obs, b.sig, b.out, b.flags, b.final_obs, b.final_sig, b.rec, b.actions,
                                    venv._rng_state, venv._has_rng, venv._needs_reset))
    return {"n": n, "bytes_per_env_after_reset": (r_reset - r0) / n, "bytes_per_env_after_steps": (r_steps - r0) / n,
            "kernel_and_rng_arrays_per_env": arrays / n}


def memory(n: int) -> dict:
    out = subprocess.run([sys.executable, __file__, "--memory-child", str(n)], capture_output=True, text=True,
                         check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


# ----------------------------------------------------------------------------- main


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="fewer steps per repetition (same sections)")
    p.add_argument("--only", default="a,b,c,d,e", help="comma-separated sections (a-e)")
    p.add_argument("--json", type=Path, help="write the results here")
    p.add_argument("--plot", type=Path, default=ROOT / "docs" / "performance_scaling.png")
    p.add_argument("--torch-threads", type=int, default=1,
                   help="torch threads for (c) (default 1: on few cores more threads only add contention; "
                        "0 leaves torch's default)")
    p.add_argument("--memory-child", type=int, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.memory_child:
        print(json.dumps(memory_child(args.memory_child)))
        return {}
    only = set(args.only.split(","))
    q = args.quick
    res: dict = {"machine": machine(), "quick": q, "command": " ".join([Path(sys.executable).name, *sys.argv])}
    m = res["machine"]
    print(f"machine: {m['cpu']}, nproc {m['nproc']}, numba threads {m['numba_threads']}, "
          f"torch threads {m['torch_threads']}; python {m['python']}, numpy {m['numpy']}, numba {m['numba']}, "
          f"gymnasium {m['gymnasium']}, SB3 {m['stable_baselines3']}; load average {m['loadavg_at_start']}",
          flush=True)
    if "b" in only or "e" in only:
        from qcar_env.vector_env import PARALLEL_MIN_ENVS, QuarterCarMRVectorEnv

        t = time.perf_counter()
        w = QuarterCarMRVectorEnv(num_envs=PARALLEL_MIN_ENVS, parallel=True)
        w.reset(seed=0)
        w.step(np.ones((PARALLEL_MIN_ENVS, 1)))
        print(f"(parallel kernel compiled in {time.perf_counter() - t:.1f} s)", flush=True)
    if "a" in only:
        r = res["a"] = single_env(5000 if q else 20000)
        print(f"(a) single env via gym.make: QuarterCarMR-v0 {_fmt(r['qcar'])} steps/s, CartPole-v1 "
              f"{_fmt(r['cartpole'])} steps/s: ratio {r['ratio']:.2f}x, {_verdict(r['ratio'], 3.0)}\n"
              f"    with info_keys=() (an empty step info): {_fmt(r['qcar_no_info'])} steps/s = "
              f"{r['no_info_ratio']:.2f}x CartPole\n"
              f"    with info_keys='all' (the energy integrals too): {_fmt(r['qcar_all_info'])} steps/s = "
              f"{r['all_info_ratio']:.2f}x CartPole\n"
              f"    a no-op env through the same wrappers: {_fmt(r['noop'])} steps/s = {r['noop_ratio']:.2f}x "
              f"CartPole (the ceiling of any env via gym.make)\n"
              f"    import qcar_env: {r['import_s']:.2f} s (target < 1 s)", flush=True)
    if "b" in only:
        r = res["b"] = vector_env(20 if q else 60, episode_reps=1 if q else 3)
        print(f"(b) vector env N={r['n']}: CartPoleVectorEnv {_fmt(r['cartpole_vector'])} steps/s\n"
              f"    serial   {_fmt(r['serial'])} steps/s (kernel alone {_fmt(r['serial_kernel_only'])}, Python side "
              f"{100 * r['python_share_serial']:.1f}%): ratio {r['ratio_serial']:.3f}x, "
              f"{_verdict(r['ratio_serial'], 0.5)}\n"
              f"    parallel {_fmt(r['parallel'])} steps/s (kernel alone {_fmt(r['parallel_kernel_only'])}, Python "
              f"side {100 * r['python_share_parallel']:.1f}%): ratio {r['ratio_parallel']:.3f}x, "
              f"{_verdict(r['ratio_parallel'], 0.5)}\n"
              f"    parallel over a whole 1000-step episode, its autoreset of all {r['n']} envs included: "
              f"{_fmt(r['parallel_whole_episode'])} steps/s, ratio {r['ratio_parallel_whole_episode']:.3f}x "
              f"(rounds of their own against CartPoleVectorEnv)", flush=True)
    if "c" in only:
        r = res["c"] = sb3_rollouts(32 if q else 128, torch_threads=args.torch_threads)
        print(f"(c) SB3 PPO collect_rollouts, N={r['n']}, n_steps={r['n_steps']}, torch threads "
              f"{r['torch_threads']}: SB3VecEnv {_fmt(r['ppo_adapter'])}, DummyVecEnv {_fmt(r['ppo_dummy'])} "
              f"steps/s: ratio {r['ratio']:.2f}x, {_verdict(r['ratio'], 2.0)}\n"
              f"    SB3VecEnv(info_keys=()) {_fmt(r['ppo_adapter_no_infos'])} steps/s: ratio "
              f"{r['ratio_no_infos']:.2f}x\n"
              f"    VecEnv.step alone: SB3VecEnv {_fmt(r['step_adapter'])} (info_keys=(): "
              f"{_fmt(r['step_adapter_no_infos'])}), DummyVecEnv {_fmt(r['step_dummy'])} steps/s: ratio "
              f"{r['step_ratio']:.1f}x", flush=True)
    if "d" in only:
        r = res["d"] = memory(65536)
        kb = r["bytes_per_env_after_steps"] / 1024
        print(f"(d) memory N={r['n']}: RSS growth {r['bytes_per_env_after_reset']:.0f} B/env after reset, "
              f"{r['bytes_per_env_after_steps']:.0f} B/env after 10 steps ({kb:.2f} KB/env; kernel + rng arrays "
              f"{r['kernel_and_rng_arrays_per_env']:.0f} B/env), {_verdict(kb, 2.0, higher=False)}", flush=True)
    if "e" in only:
        print("(e) scaling:", flush=True)
        rows = res["e"] = scaling([1, 16, 256, 4096, 65536], 100_000 if q else 400_000)
        plot_scaling(rows, args.plot)
        print(f"    plot: {args.plot}")
        print("\n| N | serial | parallel=True (serial below 256) | CartPoleVectorEnv | serial / CartPole | "
              "parallel / CartPole |\n|---|---|---|---|---|---|")
        for r in rows:
            print(f"| {r['n']} | {_fmt(r['serial'])} | {_fmt(r['parallel'])} | {_fmt(r['cartpole_vector'])} | "
                  f"{r['ratio_serial']:.3f} | {r['ratio_parallel']:.3f} |")
    res["loadavg_at_end"] = _loadavg()
    print(f"load average at the end: {res['loadavg_at_end']} (other processes on the machine skew every figure; "
          "the ratios are measured side by side)")
    if args.json:
        args.json.write_text(json.dumps(res, indent=2))
    return res


if __name__ == "__main__":
    main()
