"""A benchmark suite: its rows (agent on a damper), scenarios and seeds, read from YAML or a
mapping and checked key by key (``load_suite``); see :mod:`agents.benchmark` for the keys."""

from __future__ import annotations

import importlib
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
import yaml

from qcar_env.config import CONFIG_DIR, EnvConfig

from .. import controllers as ctl
from .. import headroom as _headroom  # noqa: F401  (registers the rows oracle and passive_best)
from .. import mpc as _mpc  # noqa: F401  (registers the row mpc_preview)
from .. import rl as _rl  # noqa: F401  (registers the pretrained RL rows ppo and sac)
from .cell_env import env_files, observation_union, resolve_rows, scenario_env

__all__ = ["SUITE_DIR", "DEFAULT_VALIDATION", "RUN_PREFIX", "Row", "Scenario", "Suite", "suite_names",
           "load_suite", "import_plugins"]

SUITE_DIR = CONFIG_DIR / "benchmark"

_SUITE_KEYS = ("name", "description", "env", "scenarios", "agents", "baseline", "seeds", "first_seed", "skip",
               "hysteresis", "plugins", "validation_seeds", "gains")
#: default validation seeds (``validation_seeds``): first, count
DEFAULT_VALIDATION = (1000, 3)
_SCENARIO_KEYS = ("road", "env", "skip", "step_time")
_AGENT_KEYS = ("agent", "damper", "label", "params")

#: prefix of a row that is a ``qcar train`` output folder: ``run:PATH``
RUN_PREFIX = "run:"


@dataclass
class Row:
    """One table row: an agent on a damper."""

    label: str
    agent: str
    damper: Any = None  # entry's damper (name or mapping); None: the scenario's / suite's
    params: dict[str, Any] = field(default_factory=dict)
    setting: str | None = None  # the suite's gains setting (controllers.yaml `settings:`)

    def make(self) -> Any:
        """A fresh instance of the row's agent (a trained run for ``run:PATH``)."""
        if self.agent.startswith(RUN_PREFIX):
            from ..rl import SB3Agent

            if self.params:
                raise ValueError(f"{self.agent}: a trained run takes no params; unexpected {sorted(self.params)}")
            return SB3Agent(self.agent[len(RUN_PREFIX):])
        return ctl.make_agent(self.agent, setting=self.setting, **self.params)


@dataclass
class Scenario:
    """One road of a suite, with its env overrides and metric settings."""

    label: str
    road: Any
    env: dict[str, Any] = field(default_factory=dict)
    skip: float = 0.0
    step_time: float | None = None  # None: automatic (step t0, obstacle arrival)


@dataclass
class Suite:
    """A loaded suite: every row runs on every scenario for every seed."""

    name: str
    description: str
    env: dict[str, Any]
    scenarios: list[Scenario]
    rows: list[Row]
    baseline: str
    seeds: list[int]
    hysteresis: dict[str, float]
    plugins: list[str]
    source: str
    validation_seeds: list[int] = field(default_factory=list)
    gains: str | None = None
    #: whether the hash covers validation_seeds (given in the suite, or used by a row)
    _validation_used: bool = False
    _agents: dict[int, Any] = field(default_factory=dict, repr=False)
    _obs: dict[str, tuple[str, ...]] = field(default_factory=dict, repr=False)

    def agent(self, row: Row) -> Any:
        """A cached (unbound) instance of a row's agent, for its signals and attributes; rollouts
        use fresh ones (``row.make()``)."""
        if id(row) not in self._agents:
            self._agents[id(row)] = row.make()
        return self._agents[id(row)]

    def observation(self, sc: Scenario) -> tuple[str, ...]:
        """The scenario's observation: the union of the signals every row's agent reads (cached)."""
        if sc.label not in self._obs:
            # a generator: each agent is made just before its signals are read
            self._obs[sc.label] = observation_union(scenario_env(self, sc), (self.agent(r) for r in self.rows))
        return self._obs[sc.label]

    def portable(self) -> Suite:
        """A copy without the cached agent instances (trained models among them), to send to Ray
        workers; the observation cache is kept so every worker builds the same env."""
        from dataclasses import replace

        for sc in self.scenarios:
            self.observation(sc)
        return replace(self, _agents={}, _obs=dict(self._obs))

    def resolved(self) -> dict[str, Any]:
        """Plain-data config (what the hash covers), including each row's gains."""
        from qcar_env import __version__

        rows = []
        for r in self.rows:
            agent = self.agent(r)
            desc = agent.describe() if hasattr(agent, "describe") else {"name": r.agent}
            rows.append({"label": r.label, "agent": r.agent, "damper": r.damper, "params": r.params,
                         "resolved": desc})
        out = {
            "name": self.name, "version": __version__, "env": self.env, "baseline": self.baseline,
            "seeds": self.seeds, "hysteresis": self.hysteresis, "plugins": self.plugins,
            "scenarios": [{"label": s.label, "road": s.road, "env": s.env, "skip": s.skip, "step_time": s.step_time}
                          for s in self.scenarios],
            "rows": rows,
        }
        # (added only where used, so that the hashes of suites without them stay as they were)
        files = env_files(self)
        if files:
            out["env_files"] = files  # the content of every `config:` file, so editing one changes the hash
        if self.gains is not None:
            out["gains"] = self.gains
        if self._validation_used:
            out["validation_seeds"] = self.validation_seeds
        return out


def suite_names() -> list[str]:
    """The shipped suites (``configs/benchmark/*.yaml``)."""
    return sorted(p.stem for p in SUITE_DIR.glob("*.yaml"))


def _check_keys(where: str, data: Mapping[str, Any], valid: Sequence[str]) -> None:
    """Raise ValueError naming the valid keys if ``data`` has another one."""
    for k in data:
        if k not in valid:
            raise ValueError(f"{where}: unknown key {k!r}; valid keys: {list(valid)}")


def _run_label(path: str) -> str:
    """A run row's label: ``run:`` and the folder's name."""
    return RUN_PREFIX + (Path(path).name or str(path))


def _parse_agent(entry: Any) -> Row:
    if isinstance(entry, str) and entry.startswith(RUN_PREFIX):
        path = entry[len(RUN_PREFIX):].strip()
        if not path:
            raise ValueError(f"{entry!r}: give the run folder, e.g. run:runs/ppo_seed0")
        return Row(label=_run_label(path), agent=RUN_PREFIX + path)
    if isinstance(entry, str):
        name, _, damper = entry.partition("@")
        name, damper = name.strip(), damper.strip() or None
        if not name:
            raise ValueError(f"empty agent name in {entry!r}")
        return Row(label=name, agent=name, damper=damper)
    if isinstance(entry, Mapping):
        _check_keys("benchmark agent entry", entry, _AGENT_KEYS)
        if "agent" not in entry:
            raise ValueError(f"a benchmark agent entry needs an 'agent' key: {dict(entry)}")
        params = dict(entry.get("params") or {})
        return Row(label=str(entry.get("label", entry["agent"])), agent=str(entry["agent"]),
                   damper=entry.get("damper"), params=params)
    raise ValueError(f"an agent entry must be a name or a mapping, got {type(entry).__name__}")


def _parse_scenario(label: str, value: Any, default_skip: float) -> Scenario:
    from qcar_env import roads

    if value is None:
        value = label
    if isinstance(value, str) or (isinstance(value, Mapping) and "kind" in value):
        sc = Scenario(label=label, road=value if isinstance(value, str) else dict(value), skip=default_skip)
    elif isinstance(value, Mapping):
        _check_keys(f"scenario {label!r}", value, _SCENARIO_KEYS)
        road = value.get("road", label)
        sc = Scenario(label=label, road=road if isinstance(road, str) else dict(road),
                      env=dict(value.get("env") or {}), skip=float(value.get("skip", default_skip)),
                      step_time=None if value.get("step_time") is None else float(value["step_time"]))
        for k in ("road", "seed"):
            if k in sc.env:
                raise ValueError(f"scenario {label!r}: give the road as the scenario's 'road', not env.{k}")
    else:
        raise ValueError(f"scenario {label!r} must be a scenario name, a road spec or a mapping, got {value!r}")
    roads.resolve(sc.road, np.random.default_rng(0))  # validates, naming the bad field
    if not (math.isfinite(sc.skip) and sc.skip >= 0):
        raise ValueError(f"scenario {label!r}: skip must be >= 0, got {sc.skip!r}")
    return sc


def import_plugins(plugins: Iterable[str]) -> None:
    """Import a suite's plugin modules (they register their agents); a missing one raises ValueError."""
    for mod in plugins:
        try:
            importlib.import_module(mod)
        except ModuleNotFoundError as exc:
            raise ValueError(f"benchmark plugin module {mod!r} not found ({exc})") from None


def load_suite(suite: str | Path | Mapping[str, Any] = "default", *, seeds: int | None = None,
               first_seed: int | None = None, agents: Sequence[Any] | str | None = None) -> Suite:
    """A suite by name (``configs/benchmark/<name>.yaml``), file path or mapping, with the CLI's
    overrides. Unknown suites, agents, keys or roads raise ValueError listing the valid ones."""
    if isinstance(suite, Mapping):
        data, source, stem = dict(suite), "<mapping>", str(suite.get("name", "custom"))
    else:
        p = Path(suite)
        if p.suffix in (".yaml", ".yml") or p.exists():
            if not p.exists():
                raise ValueError(f"suite file {str(p)!r} not found; valid suites: {suite_names()}")
        else:
            p = SUITE_DIR / f"{suite}.yaml"
            if not p.exists():
                raise ValueError(f"unknown benchmark suite {str(suite)!r}; valid suites: {suite_names()} "
                                 "(or a path to a suite YAML file)")
        with open(p) as fh:
            data = yaml.safe_load(fh) or {}
        if not isinstance(data, dict):
            raise ValueError(f"suite file {str(p)!r} must hold a mapping")
        source, stem = str(p), p.stem
    _check_keys("benchmark suite", data, _SUITE_KEYS)
    plugins = [str(m) for m in (data.get("plugins") or [])]
    import_plugins(plugins)
    env = dict(data.get("env") or {})
    if "road" in env:
        raise ValueError("suite env: give roads under 'scenarios', not env.road")
    EnvConfig.from_dict(env)  # validate the base env arguments
    default_skip = float(data.get("skip", 0.0))
    raw_sc = data.get("scenarios")
    if not raw_sc:
        raise ValueError("a benchmark suite needs at least one scenario under 'scenarios'")
    if isinstance(raw_sc, list):
        names = [str(x) for x in raw_sc]
        dup = sorted({x for x in names if names.count(x) > 1})
        if dup:
            raise ValueError(f"scenarios listed twice: {dup}")
        raw_sc = {str(x): x for x in raw_sc}
    scenarios = [_parse_scenario(str(k), v, default_skip) for k, v in raw_sc.items()]
    if agents is None:
        agents = data.get("agents") or list(ctl.CLASSICAL_AGENTS)
    elif isinstance(agents, str):
        agents = [a for a in (s.strip() for s in agents.split(",")) if a]
    rows = [_parse_agent(a) for a in agents]
    baseline = str(data.get("baseline", "passive"))
    if not any(r.label == baseline for r in rows):
        rows.insert(0, _parse_agent(baseline))
    for r in rows:
        if r.agent.startswith(RUN_PREFIX):
            continue  # a run folder: checked when its row is made (rl.SB3Agent)
        if not ctl.is_registered(r.agent):
            raise ValueError(f"unknown agent {r.agent!r}; valid agents: {ctl.agent_names()}")
    n_seeds = int(data.get("seeds", 3) if seeds is None else seeds)
    s0 = int(data.get("first_seed", 0) if first_seed is None else first_seed)
    if n_seeds < 1:
        raise ValueError(f"seeds must be >= 1, got {n_seeds}")
    if s0 < 0:
        raise ValueError(f"first_seed must be >= 0, got {s0}")
    hyst = {"amplitude": 0.02, "frequency": 1.5, **dict(data.get("hysteresis") or {})}
    _check_keys("suite hysteresis", hyst, ("amplitude", "frequency"))
    reported = list(range(s0, s0 + n_seeds))
    validation = _validation_seeds(data.get("validation_seeds"), reported)
    gains = data.get("gains")
    if gains is not None:
        gains = str(gains)
        ctl.setting_gains(gains)  # ValueError naming the valid settings
    for r in rows:
        r.setting = gains
    suite_obj = Suite(name=str(data.get("name", stem)), description=str(data.get("description", "")), env=env,
                      scenarios=scenarios, rows=rows, baseline=baseline, seeds=reported,
                      hysteresis={k: float(v) for k, v in hyst.items()}, plugins=plugins, source=source,
                      validation_seeds=validation, gains=gains)
    suite_obj._validation_used = data.get("validation_seeds") is not None or any(
        getattr(suite_obj.agent(r), "uses_validation_seeds", False) for r in rows)
    resolve_rows(suite_obj)
    return suite_obj


def _validation_seeds(spec: Any, reported: Sequence[int]) -> list[int]:
    """The suite's validation seeds: {first, count}, a list, or None (the default: count 3 from
    1000, or from just past the reported seeds where those reach 1000). Never a reported seed."""
    rep = set(int(s) for s in reported)
    if spec is None:
        first, count = DEFAULT_VALIDATION
        if rep & set(range(first, first + count)):
            first = max(rep) + 1
        return list(range(first, first + count))
    if isinstance(spec, Mapping):
        _check_keys("suite validation_seeds", spec, ("first", "count"))
        first = int(spec.get("first", DEFAULT_VALIDATION[0]))
        count = int(spec.get("count", DEFAULT_VALIDATION[1]))
        if first < 0 or count < 1:
            raise ValueError(f"validation_seeds: need first >= 0 and count >= 1, got {dict(spec)}")
        seeds = list(range(first, first + count))
    elif isinstance(spec, (list, tuple)) and spec:
        seeds = [int(s) for s in spec]
        if len(set(seeds)) != len(seeds) or min(seeds) < 0:
            raise ValueError(f"validation_seeds must be distinct seeds >= 0, got {list(spec)}")
    else:
        raise ValueError(f"validation_seeds must be {{first, count}} or a list of seeds, got {spec!r}")
    overlap = sorted(rep & set(seeds))
    if overlap:
        raise ValueError(f"validation_seeds {overlap} are also reported seeds ({reported[0]}..{reported[-1]}); "
                         "validation seeds must be disjoint from the reported ones")
    return seeds
