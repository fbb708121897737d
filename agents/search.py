"""``qcar search``: an Optuna study of an algorithm's hyperparameters on the validation roads.

Each trial is a ``qcar train`` run (its own folder under ``OUT/trial_<n>``) with the config
file's entry for the env overridden by the trial's sample of ``SPACES[algo]``; its score is the
mean return on the fixed validation roads (``train.VALIDATION_SEED``, disjoint from training
and benchmark seeds) at each evaluation, the last one being the trial's value. A median pruner
stops trials that fall behind. The study (TPE sampler, seeded) is kept in ``OUT/study.db``
(resumable); the best trial's hyperparameters are written to ``OUT/best.yaml`` in the RL Zoo
format of ``configs/agents/<algo>.yaml``, ready to be merged there.

    qcar search --algo ppo --env QuarterCarMRAuto-v0 --trials 12 --timesteps 1000000 --out runs/search_ppo
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any, Callable

import yaml

from .train import ALGOS, load_hyperparams, train

__all__ = ["SPACES", "search", "sample"]


def _ppo(trial: Any) -> dict[str, Any]:
    width = trial.suggest_categorical("width", [64, 128, 256])
    log_std = trial.suggest_float("log_std_init", -3.0, -0.5)
    return {
        "gamma": trial.suggest_categorical("gamma", [0.9, 0.95, 0.98, 0.99]),
        "gae_lambda": trial.suggest_categorical("gae_lambda", [0.8, 0.9, 0.95]),
        "learning_rate": trial.suggest_float("learning_rate", 5e-5, 1e-3, log=True),
        "n_steps": trial.suggest_categorical("n_steps", [64, 128, 256]),
        "batch_size": trial.suggest_categorical("batch_size", [1024, 2048, 4096]),
        "n_epochs": trial.suggest_categorical("n_epochs", [5, 10, 20]),
        "clip_range": trial.suggest_categorical("clip_range", [0.1, 0.2, 0.3]),
        "policy_kwargs": f"dict(log_std_init={log_std:.3f}, squash_output=True, ortho_init=False, "
                         f"net_arch=dict(pi=[{width}, {width}], vf=[{width}, {width}]))",
    }


def _sac(trial: Any) -> dict[str, Any]:
    width = trial.suggest_categorical("width", [64, 128, 256])
    return {
        "gamma": trial.suggest_categorical("gamma", [0.9, 0.95, 0.98, 0.99]),
        "learning_rate": trial.suggest_float("learning_rate", 1e-4, 2e-3, log=True),
        "tau": trial.suggest_categorical("tau", [0.005, 0.01, 0.02]),
        "gradient_steps": trial.suggest_categorical("gradient_steps", [1, 2, 4]),
        "policy_kwargs": f"dict(net_arch=[{width}, {width}])",
    }


#: the search space of each algorithm: trial -> hyperparameter overrides (RL Zoo keys)
SPACES: dict[str, Callable[[Any], dict[str, Any]]] = {"ppo": _ppo, "sac": _sac, "tqc": _sac}


def sample(algo: str, trial: Any) -> dict[str, Any]:
    """The overrides that ``trial`` samples from ``SPACES[algo]``."""
    if algo not in SPACES:
        raise ValueError(f"no search space for algo {algo!r}; valid: {list(SPACES)}")
    return SPACES[algo](trial)


def search(algo: str, env_id: str, trials: int, timesteps: int, out: str | Path, *, seed: int = 0,
           config: str | Path | None = None, eval_freq: int = 250_000, n_startup: int = 4) -> dict[str, Any]:
    """Run (or resume) the study; returns the best trial's value, params and hyperparameters."""
    import optuna

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    base = load_hyperparams(algo, env_id, config)
    study = optuna.create_study(
        study_name=f"{algo}-{env_id}", storage=f"sqlite:///{out / 'study.db'}", load_if_exists=True,
        direction="maximize", sampler=optuna.samplers.TPESampler(seed=seed, n_startup_trials=n_startup),
        pruner=optuna.pruners.MedianPruner(n_startup_trials=n_startup, n_warmup_steps=1))

    def objective(trial: Any) -> float:
        hp = sample(algo, trial)
        scores: list[float] = []

        def on_eval(steps: int, mean_return: float) -> None:
            scores.append(mean_return)
            trial.report(mean_return, len(scores))
            if trial.should_prune():
                raise optuna.TrialPruned()

        t0 = time.time()
        train(algo, env_id, timesteps, seed, None, out / f"trial_{trial.number}", config=config,
              eval_freq=eval_freq, checkpoint_freq=10 * timesteps, progress_bar=False, hyperparams=hp,
              on_eval=on_eval, command=f"qcar search (trial {trial.number})")
        trial.set_user_attr("hyperparams", hp)
        trial.set_user_attr("wall_s", round(time.time() - t0, 1))
        meta = json.loads((out / f"trial_{trial.number}" / "metadata.json").read_text())
        return float(meta["final_eval"]["mean_return"])

    done = len([t for t in study.trials if t.state.is_finished()])
    if trials > done:
        study.optimize(objective, n_trials=trials - done)
    complete = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    if not complete:
        raise RuntimeError(f"no trial of the study in {out} completed (all pruned or failed)")
    best = study.best_trial
    entry = {**base, **best.user_attrs["hyperparams"]}
    (out / "best.yaml").write_text(
        f"# qcar search --algo {algo} --env {env_id}: best of {len(study.trials)} trials "
        f"(trial {best.number}, validation return {best.value:.1f})\n" + yaml.safe_dump({env_id: entry}, sort_keys=False))
    summary = {"best_trial": best.number, "value": best.value, "params": best.params, "hyperparams": entry,
               "trials": [{"number": t.number, "state": t.state.name, "value": t.value, "params": t.params,
                           "wall_s": t.user_attrs.get("wall_s")} for t in study.trials]}
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=str))
    return summary


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--algo", required=True, choices=[a for a in ALGOS if a in SPACES])
    p.add_argument("--env", default="QuarterCarMRAuto-v0", help="registered env id")
    p.add_argument("--trials", type=int, default=12)
    p.add_argument("--timesteps", type=int, default=1_000_000, help="env steps per trial")
    p.add_argument("--eval-freq", type=int, default=250_000, help="env steps between validations (pruning)")
    p.add_argument("--seed", type=int, default=0, help="sampler seed and training seed of every trial")
    p.add_argument("--config", default=None, help="base hyperparameter YAML (default configs/agents/<algo>.yaml)")
    p.add_argument("--out", default=None, help="study folder (default runs/search_<algo>_<env>)")


def run(args: argparse.Namespace) -> int:
    out = args.out or f"runs/search_{args.algo}_{args.env}"
    s = search(args.algo, args.env, args.trials, args.timesteps, out, seed=args.seed, config=args.config,
               eval_freq=args.eval_freq)
    print(f"best trial {s['best_trial']}: validation return {s['value']:.1f}; params {s['params']}")
    print(f"hyperparameters: {Path(out) / 'best.yaml'}; all trials: {Path(out) / 'summary.json'}")
    return 0
