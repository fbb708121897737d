"""Compare controllers on one road: the passive suspension against classical semi-active laws
of ``agents/controllers.py``, simulated with ``qcar_env.simulation.rollout`` on the same seeded
road, scored with the benchmark's metrics (``qcar_env.metrics.summarize``) and plotted.

Each controller runs on the ``QuarterCarMRAuto-v0`` setting (``configs/env/auto.yaml``) with its
own damper (the passive row has no MR damper) and the gains tuned for it (setting ``auto`` of
configs/agents/controllers.yaml), as a row of ``qcar benchmark --suite auto`` would.

    python examples/compare_controllers.py                    # 10 s -> results/examples/compare_controllers.png
    python examples/compare_controllers.py --quick --out /tmp/ex
    python examples/compare_controllers.py --agents passive,skyhook_onoff,groundhook
"""

from __future__ import annotations

import argparse
from pathlib import Path

from agents.controllers import make_agent
from agents.report import atomic_savefig, figure
from qcar_env.config import EnvConfig, load_config
from qcar_env.metrics import summarize
from qcar_env.simulation import rollout

ROAD = {"kind": "iso8608", "class": "C", "speed": 20.0}


def run_agent(name: str, seconds: float, seed: int):
    """(trajectory of seed ``seed``, metrics) of one controller on ROAD."""
    agent = make_agent(name, setting="auto")
    env = load_config("auto")  # the setting's env arguments (configs/env/auto.yaml)
    # the agent's own damper where it has one (passive: no MR damper), else the setting's MR damper
    env["damper"] = getattr(agent, "damper", None) or env["damper"]
    probe = EnvConfig.from_dict(env)
    env.update(observation=list(dict.fromkeys([*probe.observation, *agent.signals_for(probe)])), road=ROAD,
               episode_seconds=seconds)
    cfg = EnvConfig.from_dict(env)
    agent.bind(list(cfg.obs_names), cfg)
    traj = rollout(cfg, agent, seeds=[seed]).select(0)
    return traj, summarize(traj, traj.dt, cfg.vehicle.static_load)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="a 3 s road instead of 10 s")
    parser.add_argument("--agents", default="passive,skyhook_continuous,clipped_optimal",
                        help="comma-separated controllers (default passive,skyhook_continuous,clipped_optimal)")
    parser.add_argument("--out", default="results/examples", help="folder for the figure (default results/examples)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    seconds = 3.0 if args.quick else 10.0
    names = [a.strip() for a in args.agents.split(",") if a.strip()]
    results = {}
    for name in names:
        print(f"simulating {name} ...")
        results[name] = run_agent(name, seconds, args.seed)
    base = results[names[0]][1]
    print(f"\n{'controller':<22}{'a_w rms [m/s^2]':>17}{'tyre load ratio':>17}{'max travel [mm]':>17}")
    for name, (_, m) in results.items():
        pct = 100.0 * (m["wk_rms_body_acceleration"] / base["wk_rms_body_acceleration"] - 1.0)
        print(f"{name:<22}{m['wk_rms_body_acceleration']:>17.4f}{m['rms_tyre_load_ratio']:>17.4f}"
              f"{1e3 * m['max_travel']:>17.2f}   ({pct:+.1f} % a_w vs {names[0]})")

    fig, axes = figure(9.0, 7.5, 3, 1, sharex=True)
    for j, (name, (tr, _)) in enumerate(results.items()):
        style = dict(color="k", lw=1.3) if j == 0 else dict(color=f"C{j - 1}", lw=0.9)
        axes[0, 0].plot(tr.t, 1e3 * tr.z_s, label=name, **style)
        axes[1, 0].plot(tr.t, tr.ddz_s, **style)
        axes[2, 0].plot(tr.t, tr.voltage, **style)
    axes[0, 0].plot(tr.t, 1e3 * tr.road, color="0.6", lw=0.7, label="road")
    for ax, label in zip(axes[:, 0], ("displacement [mm]", "body acceleration [m/s²]", "voltage [V]")):
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=8, ncol=2)
    axes[0, 0].set_title(f"QuarterCarMRAuto-v0 setting, ISO C road at 20 m/s (seed {args.seed})")
    axes[-1, 0].set_xlabel("time [s]")
    path = Path(args.out) / "compare_controllers.png"
    atomic_savefig(fig, path)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
