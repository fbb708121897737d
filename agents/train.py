"""``qcar train``: PPO and SAC (stable-baselines3; TQC, CrossQ and RecurrentPPO of sb3-contrib)
on a qcar env (QuarterCarMR-v0, -Spencer-v0, -Auto-v0, -AutoPreview-v0).

The training env is the native vector env behind the SB3 adapter (``qcar_env.sb3``), wrapped in
``VecMonitor`` and ``VecNormalize`` (statistics saved beside the model). Hyperparameters come
from ``configs/agents/<algo>.yaml`` in the RL Baselines3 Zoo format, keyed by env id; the env's
own arguments (reward, observation, action normalisation) are that file's ``env_kwargs`` or
the env id's registered config (the RL Zoo's ids: docs/training.md) — never code in the
trainer. An ``EvalCallback`` scores the policy on fixed validation roads (seeds
``VALIDATION_SEED + i``, disjoint from training seeds and from the benchmark's seeds 0..999),
TensorBoard logs go to ``OUT/tb``, checkpoints to ``OUT/checkpoints`` (``--resume``
continues from the newest), and the final ``model.zip``, ``vecnormalize.pkl`` and
``metadata.json`` (the exact command, seed, timesteps, wall time, versions) to ``OUT``.

Seeds: training env i of run seed S starts from env seed ``TRAIN_SEED_BASE * (S + 1) + i``.
An entry's ``residual: {base, setting, scale}`` trains a residual policy on that classical law
(``agents.residual``). The run ends with an evaluation on the validation roads (in
``metadata.json``'s ``final_eval``), which ``qcar train`` prints with the paths of the model,
the statistics and the TensorBoard logs.
"""

from __future__ import annotations

import argparse
import json
import re
import shlex
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from qcar_env.config import CONFIG_DIR

ALGOS = ("ppo", "sac", "tqc", "crossq", "recurrent_ppo")
#: off-policy algorithms (their replay buffers are checkpointed)
OFF_POLICY = ("sac", "tqc", "crossq")
TRAIN_SEED_BASE = 1_000_000
VALIDATION_SEED = 2_000_000_000
EVAL_EPISODES = 8


def load_hyperparams(algo: str, env_id: str, path: str | Path | None = None) -> dict[str, Any]:
    """The hyperparameters for (algo, env_id) from an RL-Zoo-format YAML file."""
    if algo not in ALGOS:
        raise ValueError(f"unknown algo {algo!r}; valid: {list(ALGOS)}")
    p = Path(path) if path is not None else CONFIG_DIR / "agents" / f"{algo}.yaml"
    if not p.exists():
        raise ValueError(f"hyperparameter file {str(p)!r} not found")
    data = yaml.safe_load(p.read_text()) or {}
    if env_id in data:
        return dict(data[env_id])
    if "default" in data:
        return dict(data["default"])
    raise ValueError(f"{p} has no entry for {env_id!r} (nor 'default'); entries: {list(data)}")


def _eval_str(s: Any) -> Any:
    if not isinstance(s, str):
        return s
    import torch

    return eval(s, {"__builtins__": {}}, {"dict": dict, "nn": torch.nn, "True": True, "False": False})


def _schedule(value: Any) -> Any:
    if isinstance(value, str) and value.startswith("lin_"):
        v0 = float(value[4:])
        return lambda progress: progress * v0
    return value


def split_hyperparams(hp: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """(algorithm kwargs, run settings: n_envs, n_timesteps, normalize, env_kwargs, residual: the
    base law of a residual policy, ``agents.residual``, or None)."""
    hp = dict(hp)
    run = {"n_envs": int(hp.pop("n_envs", 1)), "n_timesteps": int(float(hp.pop("n_timesteps", 1e5))),
           "normalize": _eval_str(hp.pop("normalize", False)), "env_kwargs": dict(hp.pop("env_kwargs", {}) or {}),
           "residual": hp.pop("residual", None)}
    for key in ("policy_kwargs", "replay_buffer_kwargs"):
        if key in hp:
            hp[key] = _eval_str(hp[key])
    for key in ("learning_rate", "clip_range"):
        if key in hp:
            hp[key] = _schedule(hp[key])
    if "train_freq" in hp and isinstance(hp["train_freq"], list):
        hp["train_freq"] = tuple(hp["train_freq"])
    return hp, run


def make_vec_env(env_id: str, n_envs: int, env_kwargs: dict[str, Any]):
    """SB3 VecEnv over the native vector env (DummyVecEnv where the adapter is unavailable). Its
    step infos hold no signals (``info_keys=()``): SB3's algorithms and callbacks do not read
    them, and building them is most of the adapter's Python time."""
    try:
        import gymnasium as gym

        from qcar_env.sb3 import SB3VecEnv

        return SB3VecEnv(gym.make_vec(env_id, num_envs=n_envs, **env_kwargs), info_keys=())
    except ImportError:
        from stable_baselines3.common.env_util import make_vec_env as sb3_make_vec_env

        return sb3_make_vec_env(env_id, n_envs=n_envs, env_kwargs=env_kwargs)


def training_env(env_id: str, n_envs: int, run: dict[str, Any]):
    """The VecMonitor-wrapped training env of a run's settings (``split_hyperparams``): the SB3
    vector env of ``env_kwargs``, with the residual wrapper of ``residual`` where one is given."""
    from stable_baselines3.common.vec_env import VecMonitor

    v = make_vec_env(env_id, n_envs, run["env_kwargs"])
    if run["residual"] is not None:
        from .residual import ResidualVecEnv

        v = ResidualVecEnv(v, run["residual"])
    return VecMonitor(v)


def _normalize_kwargs(normalize: Any, gamma: float | None) -> dict[str, Any] | None:
    if not normalize:
        return None
    kw = dict(normalize) if isinstance(normalize, dict) else {}
    if gamma is not None:
        kw.setdefault("gamma", gamma)
    return kw


def _latest_checkpoint(ckpt_dir: Path, algo: str) -> tuple[Path, Path | None, int] | None:
    best = None
    for p in ckpt_dir.glob(f"{algo}_*_steps.zip"):
        m = re.fullmatch(rf"{algo}_(\d+)_steps\.zip", p.name)
        if m and (best is None or int(m.group(1)) > best[2]):
            vn = ckpt_dir / f"{algo}_vecnormalize_{m.group(1)}_steps.pkl"
            best = (p, vn if vn.exists() else None, int(m.group(1)))
    return best


def _tensorboard_dir(out: Path) -> str | None:
    """OUT/tb when tensorboard is installed (a dependency of qcar); None trains without logs."""
    try:
        import tensorboard  # noqa: F401
    except ImportError:
        return None
    return str(out / "tb")


def train(algo: str, env_id: str = "QuarterCarMR-v0", timesteps: int | None = None, seed: int = 0,
          n_envs: int | None = None, out: str | Path = "runs/ppo", resume: bool = False,
          config: str | Path | None = None, eval_freq: int = 20_000, checkpoint_freq: int = 50_000,
          progress_bar: bool = True, verbose: int = 0, command: str | None = None,
          hyperparams: dict[str, Any] | None = None, on_eval: Any = None) -> Path:
    """Train and save an agent; returns the output folder. ``hyperparams`` override the config
    file's entry (an Optuna trial's); ``on_eval(timesteps, mean_return)`` is called after every
    validation (it may raise to stop the run, as a pruned trial does)."""
    import stable_baselines3 as sb3
    from stable_baselines3.common.callbacks import CheckpointCallback, EvalCallback
    from stable_baselines3.common.vec_env import VecNormalize

    import qcar_env

    from .rl import algo_class

    hp_all = {**load_hyperparams(algo, env_id, config), **(hyperparams or {})}
    hp, run = split_hyperparams(hp_all)
    n_envs = int(n_envs or run["n_envs"])
    total = int(timesteps or run["n_timesteps"])
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ckpt_dir = out / "checkpoints"
    norm_kw = _normalize_kwargs(run["normalize"], hp.get("gamma"))
    cls = algo_class(algo)
    tb = _tensorboard_dir(out)

    venv = training_env(env_id, n_envs, run)
    venv.seed(TRAIN_SEED_BASE * (seed + 1))
    eval_env = training_env(env_id, EVAL_EPISODES, run)
    latest = _latest_checkpoint(ckpt_dir, algo) if resume else None
    if resume and latest is None:
        raise ValueError(f"--resume: no checkpoint in {ckpt_dir}")
    if norm_kw is not None:
        if latest is not None and latest[1] is not None:
            venv = VecNormalize.load(str(latest[1]), venv)
        else:
            venv = VecNormalize(venv, **norm_kw)
        eval_env = VecNormalize(eval_env, training=False, norm_reward=False, **{k: v for k, v in norm_kw.items()
                                                                                if k not in ("norm_reward",)})
    if latest is not None:
        model = cls.load(str(latest[0]), env=venv, device="cpu", tensorboard_log=tb)
        buf = ckpt_dir / f"{algo}_replay_buffer_{latest[2]}_steps.pkl"
        if algo in OFF_POLICY and buf.exists():
            model.load_replay_buffer(str(buf))
    else:
        model = cls(env=venv, seed=seed, device="cpu", tensorboard_log=tb, verbose=verbose, **hp)

    class _SeededEval(EvalCallback):
        """Evaluates on the same validation roads every time."""

        def _on_step(self) -> bool:
            due = self.eval_freq > 0 and self.n_calls % self.eval_freq == 0
            if due:
                self.eval_env.seed(VALIDATION_SEED)
            go = super()._on_step()
            if due and on_eval is not None:
                on_eval(self.num_timesteps, float(self.last_mean_reward))
            return go

    callbacks = [
        _SeededEval(eval_env, n_eval_episodes=EVAL_EPISODES, eval_freq=max(eval_freq // n_envs, 1),
                    log_path=str(out / "eval"), best_model_save_path=None, deterministic=True, verbose=0),
        CheckpointCallback(save_freq=max(checkpoint_freq // n_envs, 1), save_path=str(ckpt_dir), name_prefix=algo,
                           save_vecnormalize=norm_kw is not None, save_replay_buffer=(algo in OFF_POLICY)),
    ]
    remaining = total - model.num_timesteps
    t0 = time.time()
    if remaining > 0:
        model.learn(total_timesteps=remaining, callback=callbacks, progress_bar=progress_bar,
                    reset_num_timesteps=latest is None, tb_log_name=algo)
    wall = time.time() - t0
    model.save(str(out / "model.zip"))
    if isinstance(venv, VecNormalize):
        venv.save(str(out / "vecnormalize.pkl"))
    obs_names = list(venv.get_attr("obs_names")[0]) if hasattr(venv, "get_attr") else None
    prev = {}
    meta_path = out / "metadata.json"
    if latest is not None and meta_path.exists():
        prev = json.loads(meta_path.read_text())
    meta = {
        "command": command or "qcar train " + " ".join(shlex.quote(a) for a in sys.argv[2:]),
        "algo": algo, "env_id": env_id, "seed": seed, "n_envs": n_envs, "timesteps": int(model.num_timesteps),
        "wall_time_s": round(wall + float(prev.get("wall_time_s", 0.0)), 1),
        "qcar_version": qcar_env.__version__, "sb3_version": sb3.__version__,
        "hyperparams": {k: (v if isinstance(v, (int, float, str, bool, list, dict, type(None))) else str(v))
                        for k, v in hp_all.items()},
        "env_kwargs": run["env_kwargs"], "observation": obs_names,
        "v_max": float(venv.get_attr("v_max")[0]),
        "normalized_action": bool(run["env_kwargs"].get("normalized_action", False)),
        "residual": run["residual"],
    }
    from stable_baselines3.common.evaluation import evaluate_policy

    if isinstance(venv, VecNormalize) and isinstance(eval_env, VecNormalize):
        eval_env.obs_rms = venv.obs_rms
    eval_env.seed(VALIDATION_SEED)
    returns, _ = evaluate_policy(model, eval_env, n_eval_episodes=EVAL_EPISODES, deterministic=True,
                                 return_episode_rewards=True)
    meta["final_eval"] = {"mean_return": float(np.mean(returns)), "std_return": float(np.std(returns)),
                          "episodes": EVAL_EPISODES, "first_seed": VALIDATION_SEED}
    meta["tensorboard"] = tb
    tmp = meta_path.with_suffix(".tmp")
    tmp.write_text(json.dumps(meta, indent=2))
    tmp.replace(meta_path)
    venv.close()
    eval_env.close()
    return out


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--algo", required=True, choices=ALGOS)
    p.add_argument("--env", default="QuarterCarMR-v0", help="registered env id (default QuarterCarMR-v0)")
    p.add_argument("--config", default=None, help="RL-Zoo hyperparameter YAML (default configs/agents/<algo>.yaml)")
    p.add_argument("--timesteps", type=int, default=None, help="total env steps (default: the config's n_timesteps)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--n-envs", type=int, default=None)
    p.add_argument("--out", default=None, help="output folder (default runs/<algo>_seed<S>)")
    p.add_argument("--resume", action="store_true", help="continue from the newest checkpoint in OUT")
    p.add_argument("--eval-freq", type=int, default=20_000, help="env steps between evaluations")
    p.add_argument("--checkpoint-freq", type=int, default=50_000, help="env steps between checkpoints")
    p.add_argument("--no-progress", action="store_true")


def run(args: argparse.Namespace) -> int:
    out = args.out or f"runs/{args.algo}_seed{args.seed}"
    path = train(args.algo, args.env, args.timesteps, args.seed, args.n_envs, out, args.resume, args.config,
                 args.eval_freq, args.checkpoint_freq, progress_bar=not args.no_progress)
    meta = json.loads((path / "metadata.json").read_text())
    ev = meta["final_eval"]
    print(f"final evaluation: return {ev['mean_return']:.1f} ± {ev['std_return']:.1f} over {ev['episodes']} "
          f"validation roads (seeds {ev['first_seed']}..{ev['first_seed'] + ev['episodes'] - 1})")
    print(f"model: {path / 'model.zip'} ({meta['timesteps']} steps, {meta['wall_time_s']} s)")
    if (path / "vecnormalize.pkl").exists():
        print(f"observation statistics: {path / 'vecnormalize.pkl'}")
    print(f"validation curve: {path / 'eval' / 'evaluations.npz'}")
    if meta.get("tensorboard"):
        print(f"TensorBoard logs: {meta['tensorboard']}  (tensorboard --logdir {meta['tensorboard']})")
    else:
        print("TensorBoard logs: none (tensorboard is not installed)")
    suite = "auto" if meta["env_id"].startswith("QuarterCarMRAuto") else "iso"
    print(f"benchmark it: qcar benchmark --suite {suite} --agents passive,run:{path}")
    return 0


__all__ = ["train", "load_hyperparams", "split_hyperparams", "make_vec_env", "plot_learning_curves", "ALGOS",
           "VALIDATION_SEED"]


def plot_learning_curves(runs: dict[str, list[Path]], path: str | Path) -> Path:
    """Validation return vs env steps (mean and min-max over seeds) of ``{label: [run dirs]}``,
    from each run's ``eval/evaluations.npz``; saves a PNG."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from .report import atomic_savefig

    fig = Figure(figsize=(7, 4.2))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    for label, dirs in runs.items():
        curves = [np.load(Path(d) / "eval" / "evaluations.npz") for d in dirs]
        n = min(len(c["timesteps"]) for c in curves)
        steps = curves[0]["timesteps"][:n]
        ret = np.array([c["results"][:n].mean(axis=1) for c in curves])
        ax.plot(steps, ret.mean(axis=0), label=f"{label} (mean of {len(dirs)} seeds)")
        ax.fill_between(steps, ret.min(axis=0), ret.max(axis=0), alpha=0.25)
    ax.set_xlabel("env steps")
    ax.set_ylabel(f"validation return ({EVAL_EPISODES} fixed roads)")
    ax.grid(True, lw=0.3)
    ax.legend()
    fig.tight_layout()
    path = Path(path)
    atomic_savefig(fig, path, dpi=110)
    return path
