"""Make and step a qcar env, and plot one trajectory: road, body displacement, body acceleration
and damper voltage.

The env is ``QuarterCarMRAuto-v0`` (a passenger-car corner with a vehicle-scale MR damper) on an
ISO 8608 class C road at 20 m/s; the policy is a plain on-off skyhook written here in a few lines
(high voltage when the body moves in the direction of the suspension's stretching), read from the
step info, which holds the signals of every step.

    python examples/env_trajectory.py                 # 10 s episode -> results/examples/trajectory.png
    python examples/env_trajectory.py --quick --out /tmp/ex
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import numpy as np

import qcar_env  # noqa: F401  (registers the QuarterCarMR* envs)
from agents.report import atomic_savefig, figure


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="a 2 s episode instead of 10 s")
    parser.add_argument("--out", default="results/examples", help="folder for the figure (default results/examples)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    seconds = 2.0 if args.quick else 10.0
    env = gym.make("QuarterCarMRAuto-v0", road={"kind": "iso8608", "class": "C", "speed": 20.0},
                   episode_seconds=seconds)
    obs, info = env.reset(seed=args.seed)
    names = list(env.unwrapped.obs_names)  # the observation's columns
    v_max = float(env.action_space.high[0])
    print(f"env QuarterCarMRAuto-v0: observation {names}, action 0..{v_max:g} V, {seconds:g} s episode")

    log: dict[str, list[float]] = {k: [] for k in ("t", "road", "z_s", "ddz_s", "voltage")}
    total, steps, done = 0.0, 0, False
    while not done:
        # on-off skyhook: firm when the body velocity and the damper's stretching rate have the same sign
        firm = obs[names.index("dz_s")] * obs[names.index("dtravel")] > 0
        obs, reward, terminated, truncated, info = env.step(np.array([v_max if firm else 0.0], dtype=np.float32))
        for k in log:
            log[k].append(float(info[k]))
        total += float(reward)
        steps += 1
        done = terminated or truncated
        if steps % 200 == 0:
            print(f"  step {steps}: t = {info['t']:.2f} s, z_s = {1e3 * info['z_s']:+.1f} mm")
    env.close()

    t, acc = np.array(log["t"]), np.array(log["ddz_s"])
    print(f"steps: {steps}")
    print(f"return: {total:.3f}")
    print(f"rms body acceleration [m/s^2]: {np.sqrt(np.mean(acc ** 2)):.4f}")
    print(f"mean voltage [V]: {np.mean(log['voltage']):.3f}")

    fig, axes = figure(8.0, 8.0, 4, 1, sharex=True)
    panels = [("road", 1e3, "road height [mm]"), ("z_s", 1e3, "body displacement [mm]"),
              ("ddz_s", 1.0, "body acceleration [m/s²]"), ("voltage", 1.0, "damper voltage [V]")]
    for ax, (key, scale, label) in zip(axes[:, 0], panels):
        ax.plot(t, scale * np.array(log[key]), lw=0.9)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[0, 0].set_title(f"QuarterCarMRAuto-v0, ISO C road at 20 m/s, on-off skyhook (seed {args.seed})")
    axes[-1, 0].set_xlabel("time [s]")
    path = Path(args.out) / "trajectory.png"
    atomic_savefig(fig, path)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
