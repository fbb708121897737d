"""``qcar sweep``: Ray Tune over ``qcar train``, an Optuna search space and training seeds from a
YAML file (``configs/sweep/<name>.yaml`` or any path), trials as Ray tasks (docs/distributed.md).

    qcar sweep --space ppo_auto --out runs/sweep_ppo --workers 2
    qcar sweep --space ppo_auto --address auto            # on a cluster (`ray start --head`)

Each trial samples the space (Optuna's TPE through ``ray.tune.search.optuna.OptunaSearch``,
seeded), trains one standard ``qcar train`` run folder per training seed
(``OUT/trials/<trial>/seed_<s>``: model, statistics, metadata.json, evaluations) and scores the
mean of their final validation returns (``train.VALIDATION_SEED``). The best trial's
hyperparameters are written to ``OUT/best.yaml`` in the RL Zoo format of
``configs/agents/<algo>.yaml`` (the base entry with the trial's values), every trial to
``OUT/summary.json``; Tune's own records go to ``OUT/tune``.

A space file holds:

| key           | meaning                                                                   |
|---------------|---------------------------------------------------------------------------|
| `algo`, `env` | the algorithm (``qcar train --algo``) and the env id                      |
| `config`      | base RL-Zoo hyperparameter file (default ``configs/agents/<algo>.yaml``)  |
| `timesteps`, `eval_freq` | env steps per run and between validations                      |
| `trials`      | number of sampled configurations                                          |
| `seeds`       | training seeds of every configuration (the score is their mean)          |
| `sampler_seed`| the Optuna sampler's seed                                                 |
| `fixed`       | hyperparameters every trial gets (e.g. `n_envs`)                          |
| `space`       | name -> `{choice: [...]}`, `{uniform: [lo, hi]}`, `{loguniform: [lo, hi]}` or `{randint: [lo, hi]}` (hi excluded) |
| `templates`   | hyperparameter -> Python format string of sampled names (e.g. `policy_kwargs` from `width`); names used there are not passed on themselves |
"""

from __future__ import annotations

import argparse
import json
import string
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import yaml

from qcar_env.config import CONFIG_DIR

from .distributed import check_workers, ray_session, require_ray
from .train import ALGOS, load_hyperparams

__all__ = ["SWEEP_DIR", "DISTRIBUTIONS", "SweepSpec", "load_sweep", "trial_hyperparams", "sweep", "add_arguments",
           "run"]

SWEEP_DIR = CONFIG_DIR / "sweep"
DISTRIBUTIONS = ("choice", "uniform", "loguniform", "randint")
_KEYS = ("algo", "env", "config", "timesteps", "eval_freq", "trials", "seeds", "sampler_seed", "fixed", "space",
         "templates")


@dataclass
class SweepSpec:
    """A loaded space file (see the module's table)."""

    algo: str
    env: str
    space: dict[str, dict[str, list[Any]]]
    config: str | None = None
    timesteps: int = 1_000_000
    eval_freq: int = 250_000
    trials: int = 12
    seeds: list[int] = field(default_factory=lambda: [0])
    sampler_seed: int = 0
    fixed: dict[str, Any] = field(default_factory=dict)
    templates: dict[str, str] = field(default_factory=dict)


def sweep_names() -> list[str]:
    """The space files shipped in configs/sweep."""
    return sorted(p.stem for p in SWEEP_DIR.glob("*.yaml"))


def load_sweep(space: str | Path | Mapping[str, Any], **overrides: Any) -> SweepSpec:
    """A space file (a name in configs/sweep, a path or a mapping), checked key by key; non-None
    ``overrides`` (trials, timesteps, seeds, ...) replace its values."""
    if isinstance(space, Mapping):
        data = dict(space)
    else:
        p = Path(space)
        if not p.exists():
            p = SWEEP_DIR / f"{space}.yaml"
        if not p.exists():
            raise ValueError(f"sweep space {str(space)!r} not found; shipped: {sweep_names()} (or a YAML path)")
        data = yaml.safe_load(p.read_text()) or {}
    data.update({k: v for k, v in overrides.items() if v is not None})
    bad = [k for k in data if k not in _KEYS]
    if bad:
        raise ValueError(f"unknown sweep key(s) {bad}; valid keys: {list(_KEYS)}")
    for k in ("algo", "env", "space"):
        if k not in data:
            raise ValueError(f"sweep space needs {k!r}")
    if data["algo"] not in ALGOS:
        raise ValueError(f"unknown algo {data['algo']!r}; valid: {list(ALGOS)}")
    sp = data["space"]
    if not isinstance(sp, Mapping) or not sp:
        raise ValueError("sweep 'space' must map names to distributions")
    for name, dist in sp.items():
        if not (isinstance(dist, Mapping) and len(dist) == 1 and next(iter(dist)) in DISTRIBUTIONS):
            raise ValueError(f"space {name!r}: give one of {list(DISTRIBUTIONS)}, e.g. {{choice: [a, b]}}; "
                             f"got {dist!r}")
        kind, args = next(iter(dist.items()))
        if not isinstance(args, list) or (kind == "choice" and not args) or (kind != "choice" and len(args) != 2):
            raise ValueError(f"space {name!r}: {kind} takes {'a non-empty list' if kind == 'choice' else '[lo, hi]'}, "
                             f"got {args!r}")
    templates = {str(k): str(v) for k, v in (data.get("templates") or {}).items()}
    for k, t in templates.items():
        missing = [n for n in _template_names(t) if n not in sp]
        if missing:
            raise ValueError(f"template {k!r} uses {missing}, which the space does not sample")
    seeds = data.get("seeds", [0])
    seeds = [int(s) for s in (seeds if isinstance(seeds, list) else [seeds])]
    if not seeds:
        raise ValueError("sweep 'seeds' must list at least one training seed")
    spec = SweepSpec(algo=str(data["algo"]), env=str(data["env"]), space={k: dict(v) for k, v in sp.items()},
                     config=data.get("config"), timesteps=int(data.get("timesteps", 1_000_000)),
                     eval_freq=int(data.get("eval_freq", 250_000)), trials=int(data.get("trials", 12)),
                     seeds=seeds, sampler_seed=int(data.get("sampler_seed", 0)), fixed=dict(data.get("fixed") or {}),
                     templates=templates)
    if spec.trials < 1 or spec.timesteps < 1:
        raise ValueError("sweep 'trials' and 'timesteps' must be >= 1")
    load_hyperparams(spec.algo, spec.env, spec.config)  # the base entry must exist
    return spec


def _template_names(template: str) -> list[str]:
    return [f.split(".")[0].split("[")[0] for _, f, _, _ in string.Formatter().parse(template) if f]


def trial_hyperparams(spec: SweepSpec, sample: Mapping[str, Any]) -> dict[str, Any]:
    """The RL-Zoo overrides of one sampled point: ``fixed``, the sampled names no template uses,
    and each template filled in."""
    used = {n for t in spec.templates.values() for n in _template_names(t)}
    hp = dict(spec.fixed)
    hp.update({k: v for k, v in sample.items() if k not in used})
    hp.update({k: t.format(**sample) for k, t in spec.templates.items()})
    return hp


def _tune_space(spec: SweepSpec) -> dict[str, Any]:
    from ray import tune

    make = {"choice": lambda a: tune.choice(a), "uniform": lambda a: tune.uniform(float(a[0]), float(a[1])),
            "loguniform": lambda a: tune.loguniform(float(a[0]), float(a[1])),
            "randint": lambda a: tune.randint(int(a[0]), int(a[1]))}
    return {k: make[next(iter(d))](next(iter(d.values()))) for k, d in spec.space.items()}


def sweep(spec: SweepSpec, out: str | Path, *, workers: int | None = None, address: str | None = None,
          verbose: int = 0) -> dict[str, Any]:
    """Run the sweep into ``out`` (trials at most ``workers`` at a time); the summary written to
    ``OUT/summary.json`` (best trial, its hyperparameters, every trial)."""
    require_ray("qcar sweep")
    workers = check_workers(workers, address)
    out = Path(out).resolve()
    if (out / "tune").exists():
        raise ValueError(f"{out / 'tune'} exists (a previous sweep); use another --out or delete it")
    out.mkdir(parents=True, exist_ok=True)
    base = load_hyperparams(spec.algo, spec.env, spec.config)

    def trainable(sample: dict[str, Any]) -> None:
        from ray import tune

        from .train import train

        hp = trial_hyperparams(spec, sample)
        name = tune.get_context().get_trial_id()
        returns = {}
        for s in spec.seeds:
            folder = out / "trials" / name / f"seed_{s}"
            train(spec.algo, spec.env, spec.timesteps, s, None, folder, config=spec.config,
                  eval_freq=spec.eval_freq, checkpoint_freq=10 * spec.timesteps, progress_bar=False,
                  hyperparams=hp, command=f"qcar sweep (trial {name}, seed {s})")
            returns[s] = float(json.loads((folder / "metadata.json").read_text())["final_eval"]["mean_return"])
        tune.report({"mean_return": sum(returns.values()) / len(returns), "folder": str(out / "trials" / name),
                     **{f"return_seed_{s}": r for s, r in returns.items()}})

    with ray_session(workers or 1, address) as ray_mod:
        from ray import tune
        from ray.tune.search.optuna import OptunaSearch

        concurrent = workers or max(1, int(ray_mod.cluster_resources().get("CPU", 1)))
        tuner = tune.Tuner(
            tune.with_resources(trainable, {"cpu": 1}), param_space=_tune_space(spec),
            tune_config=tune.TuneConfig(
                search_alg=OptunaSearch(metric="mean_return", mode="max", seed=spec.sampler_seed),
                num_samples=spec.trials, max_concurrent_trials=concurrent),
            run_config=tune.RunConfig(name="tune", storage_path=str(out), verbose=verbose,
                                      failure_config=tune.FailureConfig(max_failures=1)))
        results = tuner.fit()
    trials = []
    for r in results:
        m = r.metrics or {}
        trials.append({"trial": m.get("trial_id"), "config": r.config, "mean_return": m.get("mean_return"),
                       "folder": m.get("folder"), "error": None if r.error is None else str(r.error)})
    done = [t for t in trials if t["mean_return"] is not None]
    if not done:
        raise RuntimeError(f"no trial of the sweep in {out} finished: {[t['error'] for t in trials]}")
    best = max(done, key=lambda t: t["mean_return"])
    entry = {**base, **trial_hyperparams(spec, best["config"])}
    (out / "best.yaml").write_text(
        f"# qcar sweep --algo {spec.algo} --env {spec.env}: best of {len(trials)} trials x seeds {spec.seeds} "
        f"(trial {best['trial']}, mean validation return {best['mean_return']:.1f})\n"
        + yaml.safe_dump({spec.env: entry}, sort_keys=False))
    summary = {"best_trial": best["trial"], "value": best["mean_return"], "params": best["config"],
               "hyperparams": entry, "folder": best["folder"], "seeds": spec.seeds, "trials": trials}
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=str))
    return summary


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``qcar sweep``."""
    p.add_argument("--space", required=True,
                   help=f"space file: a name in configs/sweep ({', '.join(sweep_names())}) or a YAML path")
    p.add_argument("--trials", type=int, default=None, help="sampled configurations (default: the file's)")
    p.add_argument("--timesteps", type=int, default=None, help="env steps per run (default: the file's)")
    p.add_argument("--seeds", default=None, help="comma-separated training seeds (default: the file's)")
    p.add_argument("--out", default=None, help="sweep folder (default runs/sweep_<space>)")
    p.add_argument("--workers", type=int, default=None,
                   help="trials at a time; without --address an embedded local Ray with N CPUs (default 1)")
    p.add_argument("--address", default=None, help="join a running Ray cluster: 'auto', 'host:port', 'ray://host:port'")


def run(args: argparse.Namespace) -> int:
    """``qcar sweep``."""
    seeds = None if args.seeds is None else [int(s) for s in str(args.seeds).split(",") if s.strip()]
    spec = load_sweep(args.space, trials=args.trials, timesteps=args.timesteps, seeds=seeds)
    out = args.out or f"runs/sweep_{Path(str(args.space)).stem}"
    try:
        s = sweep(spec, out, workers=args.workers, address=args.address)
    except ImportError as exc:
        print(f"qcar sweep: error: {exc}", file=sys.stderr)
        return 2
    print(f"best trial {s['best_trial']}: mean validation return {s['value']:.1f} over seeds {s['seeds']}; "
          f"params {s['params']}")
    print(f"hyperparameters (RL Zoo format): {Path(out) / 'best.yaml'}; all trials: {Path(out) / 'summary.json'}")
    return 0
