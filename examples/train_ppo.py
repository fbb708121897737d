"""Train PPO on ``QuarterCarMRAuto-v0`` for a few minutes, plot its learning curve and
benchmark the run against the passive suspension and the tuned clipped-optimal law.

The training is ``qcar train``'s (``agents.train.train``: the shipped hyperparameters of
configs/agents/ppo.yaml, a residual policy on clipped_optimal, VecNormalize, evaluations on fixed
validation roads, TensorBoard logs); the run folder then becomes a benchmark row ``run:DIR``, as
``qcar benchmark --suite auto --agents passive,clipped_optimal,run:DIR`` makes it.

    python examples/train_ppo.py                           # 1 M steps (a few minutes on 2 cores)
    python examples/train_ppo.py --quick --out /tmp/ex     # 4096 steps, small batches, a short benchmark
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from agents.benchmark import load_suite, run_benchmark
from agents.plot import plot_runs
from agents.train import load_hyperparams, train

ENV_ID = "QuarterCarMRAuto-v0"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true",
                        help="4096 steps on 16 envs, 1 s episodes, small PPO batches; a 2-scenario, 2-seed benchmark")
    parser.add_argument("--timesteps", type=int, default=None, help="env steps (default 1000000, --quick 4096)")
    parser.add_argument("--out", default="results/examples", help="folder for the run, the benchmark and the figures "
                                                              "(default results/examples)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    out = Path(args.out)
    run_dir = out / "ppo_run"
    if args.quick:
        # an update every 16 x 128 = 2048 steps (the shipped 64 x 128 would be one update in 8192), and
        # 1 s episodes: the evaluations (8 episodes each) take most of a short run's time
        timesteps, n_envs, eval_freq = args.timesteps or 4096, 16, 2048
        env_kwargs = {**load_hyperparams("ppo", ENV_ID)["env_kwargs"], "episode_seconds": 1.0}
        hyperparams = {"batch_size": 512, "n_epochs": 4, "env_kwargs": env_kwargs}
    else:
        timesteps, n_envs, hyperparams = args.timesteps or 1_000_000, None, {}
        eval_freq = max(timesteps // 10, 1)  # ten points on the learning curve
    print(f"training PPO on {ENV_ID} for {timesteps} steps -> {run_dir}")
    train("ppo", ENV_ID, timesteps=timesteps, n_envs=n_envs, seed=args.seed, out=run_dir, eval_freq=eval_freq,
          progress_bar=True, hyperparams=hyperparams, command=f"examples/train_ppo.py --out {args.out}")
    meta = json.loads((run_dir / "metadata.json").read_text())
    ev = meta["final_eval"]
    print(f"trained {meta['timesteps']} steps in {meta['wall_time_s']} s")
    print(f"final validation return: {ev['mean_return']:.2f} over {ev['episodes']} roads")
    for path in plot_runs([run_dir], out):
        print(f"wrote {path}")

    # the run as a benchmark row, on suite auto's roads (a short version of it with --quick)
    if args.quick:
        suite = load_suite({"name": "example_ppo", "env": {"config": "auto", "episode_seconds": 2.0}, "gains": "auto",
                            "scenarios": {"iso_C": {"kind": "iso8608", "class": "C", "speed": 20.0},
                                          "bump": "bump"},
                            "agents": ["passive", "clipped_optimal", f"run:{run_dir}"], "seeds": 2})
    else:
        suite = load_suite("auto", seeds=3, agents=f"passive,clipped_optimal,run:{run_dir}")
    result = run_benchmark(suite, out / "benchmark", progress=True, echo=print)
    key = f"{suite.rows[-1].label}@"
    for sc, rows in result.summary.items():
        for row, metrics in rows.items():
            if row.startswith(key):
                m = metrics["wk_rms_body_acceleration"]
                print(f"run a_w on {sc}: {m['mean']:.4f} m/s^2 ({m['pct_vs_baseline']:+.1f} % vs passive)")
    print(f"wrote {out / 'benchmark' / 'results.md'}")


if __name__ == "__main__":
    main()
