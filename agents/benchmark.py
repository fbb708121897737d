"""``qcar benchmark``: every agent on the same seeded roads, metrics per seed, tables and figures.

    qcar benchmark                                   # the quick `default` suite -> results/default
    qcar benchmark --suite paper --seeds 5           # configs/benchmark/paper.yaml
    qcar benchmark --suite my_suite.yaml --agents passive,skyhook_onoff,add --out /tmp/run

A suite (``configs/benchmark/<name>.yaml`` or any YAML file) holds:

| key          | meaning                                                                                  |
|--------------|------------------------------------------------------------------------------------------|
| `name`       | suite name (default: the file's stem); the default output folder is `results/<name>`    |
| `description`| free text                                                                                |
| `env`        | base `QuarterCarMR-v0` arguments (vehicle, damper, damper_input, episode_seconds = the duration, voltage_lag, ...); `config: auto` starts from `configs/env/auto.yaml` (the other keys override it) |
| `scenarios`  | list of scenario names, or mapping label -> scenario name / road spec / {road, env, skip, step_time}; a scenario's `env` overrides the suite's, and its own `config:` replaces everything the suite's env gave (its keys override that file) |
| `agents`     | list of `name`, `name@damper` or {agent, damper, label, params}                         |
| `baseline`   | the reference row for "% vs" (default `passive`; added first if missing)                 |
| `seeds`, `first_seed` | seeds first_seed .. first_seed + seeds - 1 (one env per seed, batched)          |
| `validation_seeds` | seeds for rows that tune themselves (`passive_best`): {first, count} or a list; default {first: 1000, count: 3} (moved past the reported seeds if they overlap); never a reported seed |
| `gains`      | a gains setting of `configs/agents/controllers.yaml` (`settings: <name>:`, e.g. `auto`) for every row; a row's `params` still win |
| `skip`       | seconds dropped from the metrics (default 0; per scenario overridable)                   |
| `hysteresis` | reference sine of the hysteresis figure {amplitude, frequency}                          |
| `plugins`    | modules imported before the agents are built (they call `register_agent`, e.g. RL rows) |

Rows ``oracle`` (the clairvoyant optimum per seed, replayed open loop) and ``passive_best`` (the
best constant damper on the validation seeds) prepare themselves per cell (``agents/headroom.py``:
``agent.prepare(cfg, seeds, roads, suite=, scenario=)`` before the rollout, ``agent.cell_extra()``
stored with the cell and shown in results.md). With an ``oracle`` row the tables get a
``headroom`` column, (a_w baseline - a_w row) / (a_w baseline - a_w oracle) from the seed means.

A row is (agent, damper): an agent's own damper (``passive`` for the passive row) wins, then
``@damper`` / ``damper:`` of the entry, then the scenario's and the suite's ``env.damper``. The
env observation is the union of the signals the agents read, so every agent runs on the same
env, and ``rollout`` draws every seed's road exactly as ``env.reset(seed=s)`` would: identical
roads for every agent (the CSV's ``road_spec`` column records them).

Output (``--out``, default ``results/<suite>``), every file written atomically: ``results.csv``
(one row per agent x scenario x seed), ``results.md`` (mean ± 95 % t-interval over seeds,
% vs the baseline, best per column in bold), ``results.json`` (resolved config, its hash, the
package version, the summary), figures (``fig_<scenario>.png`` body displacement time
histories, ``improvement.png`` % vs passive, ``hysteresis_<damper>.png``), ``config.json`` and
``cells/`` (one finished agent x scenario cell each: a re-run reuses them). A folder holding
results of a different config (hash) raises instead of being overwritten.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import importlib
import io
import json
import math
import os
import re
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np
import yaml

from qcar_env.config import CONFIG_DIR, DEFAULT_OBSERVATION, OBSERVABLE, EnvConfig, load_config

from . import controllers as ctl
from . import headroom as _headroom  # noqa: F401  (registers the rows oracle and passive_best)
from . import mpc as _mpc  # noqa: F401  (registers the row mpc_preview)
from . import rl as _rl  # noqa: F401  (registers the pretrained RL rows ppo and sac)

__all__ = ["SUITE_DIR", "CSV_COLUMNS", "MAIN_METRICS", "Row", "Scenario", "Suite", "BenchmarkResult", "suite_names",
           "load_suite", "run_benchmark", "run_cell", "summarize_results", "summary_table", "overview",
           "overview_table", "add_arguments", "run", "ConfigMismatchError"]

SUITE_DIR = CONFIG_DIR / "benchmark"

#: the metrics of the tables (lower is better except ``return``)
MAIN_METRICS: tuple[str, ...] = (
    "rms_body_displacement", "peak_body_displacement", "rms_body_acceleration", "wk_rms_body_acceleration",
    "rms_travel", "max_travel", "rms_tyre_load_ratio", "settling_time", "return",
)
EXTRA_METRICS: tuple[str, ...] = ("vdv_body_acceleration", "crest_factor", "lift_off_fraction", "energy_dissipated",
                                  "mean_voltage")
CSV_COLUMNS: tuple[str, ...] = ("agent", "vehicle", "damper", "scenario", "seed", *MAIN_METRICS, *EXTRA_METRICS,
                                "damper_input", "duration", "road_spec")
HIGHER_IS_BETTER = {"return"}
#: (column header, scale) of the tables
_DISPLAY: dict[str, tuple[str, float]] = {
    "rms_body_displacement": ("rms z_s [mm]", 1e3),
    "peak_body_displacement": ("peak z_s [mm]", 1e3),
    "rms_body_acceleration": ("rms z̈_s [m/s²]", 1.0),
    "wk_rms_body_acceleration": ("a_w Wk [m/s²]", 1.0),
    "rms_travel": ("rms travel [mm]", 1e3),
    "max_travel": ("max travel [mm]", 1e3),
    "rms_tyre_load_ratio": ("rms F_tyre/F_static [%]", 100.0),
    "settling_time": ("settling [s]", 1.0),
    "return": ("return", 1.0),
}
_SUITE_KEYS = ("name", "description", "env", "scenarios", "agents", "baseline", "seeds", "first_seed", "skip",
               "hysteresis", "plugins", "validation_seeds", "gains")
#: default validation seeds (``validation_seeds``): first, count
DEFAULT_VALIDATION = (1000, 3)
_SCENARIO_KEYS = ("road", "env", "skip", "step_time")
_AGENT_KEYS = ("agent", "damper", "label", "params")


class ConfigMismatchError(ValueError):
    """The output folder holds results of a different benchmark config."""


# --------------------------------------------------------------------------- atomic files
_UMASK = os.umask(0o022)
os.umask(_UMASK)


def _atomic_write(path: Path, data: bytes | str) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data.encode() if isinstance(data, str) else data)
        os.chmod(tmp, 0o666 & ~_UMASK)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _atomic_savefig(fig: Any, path: Path, dpi: int = 110) -> None:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    _atomic_write(path, buf.getvalue())


def _json_default(o: Any) -> Any:
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, float) and not math.isfinite(o):
        return str(o)
    return str(o)


def _dumps(obj: Any, **kw: Any) -> str:
    kw.setdefault("allow_nan", True)
    return json.dumps(obj, default=_json_default, **kw)


def _strict(obj: Any) -> Any:
    """JSON-safe copy for the public files: NaN -> null, ±inf -> "inf" / "-inf"."""
    if isinstance(obj, dict):
        return {k: _strict(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_strict(v) for v in obj]
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        if math.isnan(x):
            return None
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        return x
    return obj


def _hash(obj: Any) -> str:
    return hashlib.sha256(_dumps(obj, sort_keys=True).encode()).hexdigest()[:16]


def _slug(s: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", s).strip("-") or "x"


# --------------------------------------------------------------------------- suite
@dataclass
class Row:
    """One table row: an agent on a damper."""

    label: str
    agent: str
    damper: Any = None  # entry's damper (name or mapping); None: the scenario's / suite's
    params: dict[str, Any] = field(default_factory=dict)
    setting: str | None = None  # the suite's gains setting (controllers.yaml `settings:`)

    def make(self) -> Any:
        if self.agent.startswith(RUN_PREFIX):
            from .rl import SB3Agent

            if self.params:
                raise ValueError(f"{self.agent}: a trained run takes no params; unexpected {sorted(self.params)}")
            return SB3Agent(self.agent[len(RUN_PREFIX):])
        return ctl.make_agent(self.agent, setting=self.setting, **self.params)


@dataclass
class Scenario:
    label: str
    road: Any
    env: dict[str, Any] = field(default_factory=dict)
    skip: float = 0.0
    step_time: float | None = None  # None: automatic (step t0, obstacle arrival)


@dataclass
class Suite:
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
        files = _env_files(self)
        if files:
            out["env_files"] = files  # the content of every `config:` file, so editing one changes the hash
        if self.gains is not None:
            out["gains"] = self.gains
        if self._validation_used:
            out["validation_seeds"] = self.validation_seeds
        return out


def suite_names() -> list[str]:
    return sorted(p.stem for p in SUITE_DIR.glob("*.yaml"))


def _check_keys(where: str, data: Mapping[str, Any], valid: Sequence[str]) -> None:
    for k in data:
        if k not in valid:
            raise ValueError(f"{where}: unknown key {k!r}; valid keys: {list(valid)}")


#: prefix of a row that is a ``qcar train`` output folder: ``run:PATH``
RUN_PREFIX = "run:"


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


def _import_plugins(plugins: Iterable[str]) -> None:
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
    _import_plugins(plugins)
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
    _resolve_rows(suite_obj)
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


# --------------------------------------------------------------------------- env per cell
def _damper_label(damper: Any) -> str:
    """The damper column: a preset's name (``DAMPER_PRESETS``, e.g. ``auto_mr``) for its exact
    parameter set, else the model name."""
    from qcar_env.dampers import DAMPER_PRESETS

    for name, preset in DAMPER_PRESETS.items():
        if damper == preset:
            return name
    return damper.name


def _damper_name(damper: Any) -> str:
    from qcar_env.dampers import make_damper

    return make_damper(damper).name


def _config_file(path: Any) -> dict[str, Any]:
    return load_config(str(path))


def _expand_env(base: Mapping[str, Any], env: Mapping[str, Any]) -> dict[str, Any]:
    """``env`` applied over ``base``: a ``config`` key first replaces ``base`` with that file's keys
    (``qcar_env.config.load_config``: a name in configs/env or a path), then ``env``'s other keys
    override them."""
    env = dict(env)
    path = env.pop("config", None)
    out = dict(base) if path is None else _config_file(path)
    out.update(env)
    return out


def _env_files(suite: Suite) -> dict[str, Any]:
    paths = [e["config"] for e in [suite.env, *(sc.env for sc in suite.scenarios)] if e.get("config") is not None]
    return {str(p): _config_file(p) for p in dict.fromkeys(paths)}


def _scenario_env(suite: Suite, sc: Scenario) -> dict[str, Any]:
    """The scenario's env arguments, with every ``config:`` file expanded: the suite's file < the
    suite's keys < the scenario's file < the scenario's keys."""
    return _expand_env(_expand_env({}, suite.env), sc.env)


def _row_damper(row: Row, agent: Any, base_damper: Any) -> Any:
    own = getattr(agent, "damper", None)
    if own is not None:
        if row.damper is not None and _damper_name(row.damper) != _damper_name(own):
            raise ValueError(f"agent {row.agent!r} always runs on damper {own!r}; it cannot use @{row.damper}")
        return own
    if row.damper is not None:
        return row.damper
    return base_damper if base_damper is not None else "bouc_wen"


def _agent_signals(agent: Any, cfg: EnvConfig) -> tuple[str, ...]:
    f = getattr(agent, "signals_for", None)
    sig = f(cfg) if callable(f) else getattr(agent, "signals", ())
    for s in sig:
        if s not in OBSERVABLE:
            raise ValueError(f"agent {getattr(agent, 'name', agent)!r} reads unknown signal {s!r}; "
                             f"valid signals: {list(OBSERVABLE)}")
    return tuple(sig)


def _observation(suite: Suite, sc: Scenario) -> tuple[str, ...]:
    """Union of the signals every agent reads (DEFAULT_OBSERVATION first, then OBSERVABLE order)."""
    if sc.label in suite._obs:
        return suite._obs[sc.label]
    env = _scenario_env(suite, sc)
    probe = EnvConfig.from_dict({k: v for k, v in env.items() if k not in ("observation", "obs_noise")})
    need: set[str] = set(env.get("observation") or DEFAULT_OBSERVATION)
    need |= set((env.get("obs_noise") or {}).keys())
    for r in suite.rows:
        need |= set(_agent_signals(suite.agent(r), probe))
    base = list(env.get("observation") or DEFAULT_OBSERVATION)
    suite._obs[sc.label] = tuple(base + [s for s in OBSERVABLE if s in need and s not in base])
    return suite._obs[sc.label]


def _vehicle_label(v: Any) -> str:
    """The vehicle column: the preset name ("eshkabilov" by default), "<preset>*" with overrides."""
    if v is None:
        return "eshkabilov"
    if isinstance(v, str):
        return v
    if isinstance(v, Mapping):
        extra = [k for k in v if k != "preset"]
        return str(v.get("preset", "eshkabilov")) + ("*" if extra else "")
    return "custom"


def _cell_config(suite: Suite, row: Row, sc: Scenario, agent: Any) -> EnvConfig:
    """A cell's env: the scenario's, on the row's damper, observing what every row reads, and
    with the road preview that the row's agent needs (its ``preview`` look-ahead times; the
    preview changes the observation only, not the physics)."""
    env = _scenario_env(suite, sc)
    env["damper"] = _row_damper(row, agent, env.get("damper"))
    env["observation"] = list(_observation(suite, sc))
    env["road"] = sc.road
    preview = getattr(agent, "preview", None)
    if preview is not None:
        env["preview"] = list(preview)
    return EnvConfig.from_dict(env)


def _resolve_rows(suite: Suite) -> None:
    """Validate rows: unique (label, damper) and every agent binds on every scenario."""
    seen: set[tuple[str, str]] = set()
    for sc in suite.scenarios:
        for r in suite.rows:
            agent = r.make()
            cfg = _cell_config(suite, r, sc, agent)
            agent.bind(list(cfg.obs_names), cfg)
            if sc is suite.scenarios[0]:
                key = (r.label, _damper_label(cfg.damper))
                if key in seen:
                    raise ValueError(f"row {r.label}@{key[1]} appears twice; give one a 'label'")
                seen.add(key)


def _step_time(spec: Mapping[str, Any]) -> float | None:
    kind = spec.get("kind")
    if kind == "step":
        return float(spec["t0"])
    if kind in ("bump", "pothole", "speed_hump"):
        return float(spec["position"]) / float(spec["speed"])
    return None


# --------------------------------------------------------------------------- cells
def _cell_id(row_label: str, damper: str, scenario: str) -> str:
    return f"{row_label}@{damper}__{scenario}"


def run_cell(suite: Suite, row: Row, sc: Scenario, extra: dict[str, Any] | None = None
             ) -> tuple[list[dict[str, Any]], dict[str, np.ndarray]]:
    """One rollout (all seeds batched) of a row on a scenario: per-seed metric rows and the first
    seed's body displacement / voltage trace.

    An agent with ``prepare(cfg, seeds, roads, suite=, scenario=)`` gets the cell's env config,
    seeds and roads first (the oracle solves its sequences there); an EnvConfig it returns
    replaces the cell's (same damper model). ``agent.cell_extra()`` (where defined) is merged into
    ``extra``, which the benchmark stores with the cell."""
    from qcar_env.metrics import summarize
    from qcar_env.simulation import rollout

    agent = row.make()
    cfg = _cell_config(suite, row, sc, agent)
    agent.bind(list(cfg.obs_names), cfg)
    damper = _damper_label(cfg.damper)
    roads = [sc.road] * len(suite.seeds)
    prepare = getattr(agent, "prepare", None)
    if callable(prepare):
        new = prepare(cfg, list(suite.seeds), roads, suite=suite, scenario=sc)
        if new is not None:
            if not isinstance(new, EnvConfig) or new.damper.name != cfg.damper.name:
                raise ValueError(f"{row.label}: prepare() must return None or an EnvConfig with the cell's damper "
                                 f"model {cfg.damper.name!r}")
            cfg = new
            agent.bind(list(cfg.obs_names), cfg)
    traj = rollout(cfg, agent, suite.seeds, roads=roads, record="substep")
    report = getattr(agent, "cell_extra", None)
    if extra is not None and callable(report):
        extra.update(report() or {})
    vehicle = cfg.vehicle
    vname = _vehicle_label(_scenario_env(suite, sc).get("vehicle"))
    rows = []
    for i, seed in enumerate(suite.seeds):
        tr = traj.select(i)
        spec = traj.road_spec[i]
        st = sc.step_time if sc.step_time is not None else _step_time(spec)
        m = summarize(tr, traj.dt, vehicle.static_load, skip=sc.skip, step_time=st)
        rows.append({"agent": row.label, "vehicle": vname, "damper": damper, "scenario": sc.label,
                     "seed": int(seed), **m, "damper_input": cfg.damper_input,
                     "duration": float(cfg.episode_seconds), "road_spec": _dumps(spec, sort_keys=True)})
    k = max(1, int(math.ceil(traj.t.shape[1] / 4000)))
    trace = {"t": traj.t[0, ::k].astype(np.float32), "z_s": traj.z_s[0, ::k].astype(np.float32),
             "voltage": traj.voltage[0, ::k].astype(np.float32), "road": traj.road[0, ::k].astype(np.float32)}
    return rows, trace


def _load_cell(cells: Path, cid: str, chash: str, extra: dict[str, Any] | None = None
               ) -> tuple[list[dict[str, Any]], dict[str, np.ndarray]] | None:
    jp, npz = cells / f"{_slug(cid)}.json", cells / f"{_slug(cid)}.npz"
    if not (jp.exists() and npz.exists()):
        return None
    with open(jp) as fh:
        data = json.load(fh)
    if data.get("cell_hash") != chash:
        raise ConfigMismatchError(f"cell {str(jp)!r} was made by a different config (hash {data.get('cell_hash')} "
                                  f"!= {chash}); use another --out or delete the folder")
    with np.load(npz) as z:
        trace = {k: z[k] for k in z.files}
    if extra is not None:
        extra.update(data.get("extra") or {})
    return data["rows"], trace


def _save_cell(cells: Path, cid: str, chash: str, rows: list[dict[str, Any]], trace: dict[str, np.ndarray],
               extra: Mapping[str, Any] | None = None) -> None:
    buf = io.BytesIO()
    np.savez(buf, **trace)
    _atomic_write(cells / f"{_slug(cid)}.npz", buf.getvalue())
    # the JSON is written last: its presence marks a finished cell
    data: dict[str, Any] = {"cell": cid, "cell_hash": chash, "rows": rows}
    if extra:
        data["extra"] = extra
    _atomic_write(cells / f"{_slug(cid)}.json", _dumps(data, indent=1))


# --------------------------------------------------------------------------- statistics and tables
def _stats(values: Sequence[float]) -> tuple[float, float]:
    """Mean and 95 % t-interval half-width (NaN for one seed; inf/NaN values propagate)."""
    from scipy import stats

    x = np.asarray(values, dtype=float)
    if x.size == 0:
        return math.nan, math.nan
    if not np.all(np.isfinite(x)):
        m = float(np.mean(x)) if not np.any(np.isnan(x)) else math.nan
        return m, math.nan
    mean = float(np.mean(x))
    if x.size < 2:
        return mean, math.nan
    half = float(stats.t.ppf(0.975, x.size - 1) * np.std(x, ddof=1) / math.sqrt(x.size))
    return mean, half


HEADROOM = "headroom"
HEADROOM_METRIC = "wk_rms_body_acceleration"


def _oracle_labels(suite: Suite) -> list[str]:
    """Labels of the suite's oracle rows (agent ``oracle``)."""
    return [r.label for r in suite.rows if r.agent == "oracle"]


def _tyre_factor(suite: Suite) -> float:
    """The first oracle row's tyre_factor (1.1 without one)."""
    for r in suite.rows:
        if r.agent == "oracle":
            p = getattr(suite.agent(r), "params", None)
            return float(getattr(p, "tyre_factor", 1.1))
    return 1.1


def _headroom_reference(keys: Sequence[str], key: str, oracle: Sequence[str]) -> str | None:
    """The oracle row a row is measured against: the oracle on the row's damper, else the first."""
    cands = [k for k in keys if k.rsplit("@", 1)[0] in oracle]
    if not cands:
        return None
    damper = key.rsplit("@", 1)[1]
    return next((k for k in cands if k.rsplit("@", 1)[1] == damper), cands[0])


def summarize_results(rows: list[dict[str, Any]], baseline: str, oracle: Sequence[str] | str | None = None,
                      tyre_factor: float = 1.1) -> dict[str, dict[str, dict[str, Any]]]:
    """scenario -> row key "label@damper" -> metric -> {mean, ci95, pct_vs_baseline, n}.

    With ``oracle`` (the label(s) of the oracle rows) present in a scenario, every row there also
    gets ``headroom`` -> {mean, oracle, n}: (ā_b - ā) / (ā_b - ā_o), ā the row's mean a_w
    (``wk_rms_body_acceleration``) over the seeds, ā_b the baseline's and ā_o the oracle's (the
    oracle row on the row's damper, else the first oracle row); 1 for the oracle, 0 for the
    baseline, NaN where ā_b <= ā_o. ``tyre_ok``: whether the row's mean r.m.s. tyre load ratio is
    within ``tyre_factor`` times the baseline's (the oracle's limit); rows beyond it can exceed 1."""
    groups: dict[str, dict[str, list[dict[str, Any]]]] = {}
    for r in rows:
        groups.setdefault(r["scenario"], {}).setdefault(f"{r['agent']}@{r['damper']}", []).append(r)
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for sc, by_row in groups.items():
        base_key = next((k for k in by_row if k.split("@")[0] == baseline), None)
        out[sc] = {}
        for key, rs in by_row.items():
            out[sc][key] = {}
            for m in (*MAIN_METRICS, *EXTRA_METRICS):
                mean, ci = _stats([float(r[m]) for r in rs])
                pct = math.nan
                if base_key is not None and key != base_key:
                    b = _stats([float(r[m]) for r in by_row[base_key]])[0]
                    if math.isfinite(b) and math.isfinite(mean) and b != 0:
                        pct = 100.0 * (mean - b) / abs(b)
                out[sc][key][m] = {"mean": mean, "ci95": ci, "pct_vs_baseline": pct, "n": len(rs)}
        if oracle and base_key is not None:
            labels = [oracle] if isinstance(oracle, str) else list(oracle)
            b = out[sc][base_key][HEADROOM_METRIC]["mean"]
            for key in by_row:
                ref = _headroom_reference(list(by_row), key, labels)
                if ref is None:
                    continue
                o = out[sc][ref][HEADROOM_METRIC]["mean"]
                x = out[sc][key][HEADROOM_METRIC]["mean"]
                h = math.nan
                if key == base_key:
                    h = 0.0
                elif key == ref:
                    h = 1.0 if b > o else math.nan
                elif all(math.isfinite(v) for v in (b, o, x)) and b > o:
                    h = (b - x) / (b - o)
                tl = out[sc][key]["rms_tyre_load_ratio"]["mean"]
                tl_b = out[sc][base_key]["rms_tyre_load_ratio"]["mean"]
                ok = bool(math.isfinite(tl) and tl <= tyre_factor * tl_b * (1 + 1e-3))
                out[sc][key][HEADROOM] = {"mean": h, "ci95": math.nan, "pct_vs_baseline": math.nan,
                                          "n": len(by_row[key]), "oracle": ref, "tyre_ok": ok}
    return out


def _fmt(x: float, scale: float = 1.0) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "–"
    if math.isinf(x):
        return "∞" if x > 0 else "-∞"
    v = x * scale
    a = abs(v)
    if a == 0:
        return "0"
    if a >= 1000:
        return f"{v:.0f}"
    if a >= 100:
        return f"{v:.1f}"
    if a >= 1:
        return f"{v:.2f}"
    if a >= 0.01:
        return f"{v:.3f}"
    return f"{v:.2e}"


def _pct(p: float) -> str:
    if p is None or not math.isfinite(p):
        return ""
    return f" ({p:+.0f}%)" if abs(p) >= 9.95 else f" ({p:+.1f}%)"


def _best(summary_sc: Mapping[str, Mapping[str, Any]], metric: str) -> set[str]:
    vals = {k: v[metric]["mean"] for k, v in summary_sc.items() if math.isfinite(v[metric]["mean"])}
    if not vals:
        return set()
    best = max(vals.values()) if metric in HIGHER_IS_BETTER else min(vals.values())
    return {k for k, v in vals.items() if np.isclose(v, best, rtol=1e-9, atol=0.0)}


def _columns(summary_sc: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """Table metrics: all main metrics but settling time where no row has one."""
    cols = []
    for m in MAIN_METRICS:
        if m == "settling_time" and all(math.isnan(v[m]["mean"]) for v in summary_sc.values()):
            continue
        cols.append(m)
    return cols


def summary_table(summary: Mapping[str, Mapping[str, Mapping[str, Any]]], scenario: str, *, markdown: bool = True,
                  ci: bool = True) -> str:
    """The markdown table of one scenario: mean ± CI (% vs baseline), best per column in bold."""
    sc = summary[scenario]
    cols = _columns(sc)
    hr = _has_headroom(sc)
    head = ["agent", "damper"] + [_DISPLAY[m][0] for m in cols] + (["headroom"] if hr else [])
    best = {m: _best(sc, m) for m in cols}
    best_hr = _best_headroom(sc) if hr else set()
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join(["---"] * 2 + ["--:"] * (len(cols) + hr)) + "|"]
    for key, met in sc.items():
        label, damper = key.rsplit("@", 1)
        cells = [label, damper]
        for m in cols:
            s = met[m]
            scale = _DISPLAY[m][1]
            txt = _fmt(s["mean"], scale)
            if ci and math.isfinite(s["ci95"]):
                txt += f" ± {_fmt(s['ci95'], scale)}"
            if markdown and key in best[m]:
                txt = f"**{txt}**"
            txt += _pct(s["pct_vs_baseline"])
            cells.append(txt)
        if hr:
            txt = _fmt_headroom(met)
            cells.append(f"**{txt}**" if markdown and key in best_hr else txt)
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _has_headroom(summary_sc: Mapping[str, Mapping[str, Any]]) -> bool:
    return any(HEADROOM in v for v in summary_sc.values())


def _fmt_headroom(met: Mapping[str, Any]) -> str:
    """The headroom, with † where the row's tyre load is beyond the oracle's limit."""
    hr = met.get(HEADROOM, {})
    h = hr.get("mean", math.nan)
    if h is None or not math.isfinite(h):
        return "–"
    return f"{h:.2f}" + ("" if hr.get("tyre_ok", True) else " †")


def _best_headroom(summary_sc: Mapping[str, Mapping[str, Any]]) -> set[str]:
    """The highest headroom among the causal rows (not the oracle rows) within the tyre limit."""
    vals = {k: v[HEADROOM]["mean"] for k, v in summary_sc.items()
            if HEADROOM in v and v[HEADROOM]["oracle"] != k and v[HEADROOM].get("tyre_ok", True)
            and math.isfinite(v[HEADROOM]["mean"])}
    if not vals:
        return set()
    top = max(vals.values())
    return {k for k, v in vals.items() if np.isclose(v, top, rtol=1e-9, atol=0.0)}


def _terminal_table(summary: Mapping[str, Mapping[str, Mapping[str, Any]]], scenario: str) -> str:
    sc = summary[scenario]
    cols = _columns(sc)
    hr = _has_headroom(sc)
    head = ["agent@damper"] + [_DISPLAY[m][0] for m in cols] + (["headroom"] if hr else [])
    best = {m: _best(sc, m) for m in cols}
    best_hr = _best_headroom(sc) if hr else set()
    body = []
    for key, met in sc.items():
        cells = [key]
        for m in cols:
            txt = _fmt(met[m]["mean"], _DISPLAY[m][1]) + _pct(met[m]["pct_vs_baseline"])
            cells.append(("*" if key in best[m] else "") + txt)
        if hr:
            cells.append(("*" if key in best_hr else "") + _fmt_headroom(met))
        body.append(cells)
    widths = [max(len(r[j]) for r in [head] + body) for j in range(len(head))]
    fmt_row = lambda r: "  ".join(c.ljust(widths[0]) if j == 0 else c.rjust(widths[j]) for j, c in enumerate(r))
    return "\n".join([fmt_row(head), "  ".join("-" * w for w in widths)] + [fmt_row(r) for r in body])


OVERVIEW_METRICS: tuple[str, ...] = ("wk_rms_body_acceleration", "rms_body_acceleration", "rms_body_displacement",
                                     "peak_body_displacement", "max_travel", "rms_tyre_load_ratio")


def overview(summary: Mapping[str, Mapping[str, Mapping[str, Any]]], baseline: str) -> dict[str, dict[str, Any]]:
    """row key -> metric -> {mean_pct, median_pct, wins, n}: the scenario-wise % vs baseline averaged
    over the scenarios the row ran (arithmetic mean and median), and the number of scenarios where the
    row beat the baseline."""
    keys: list[str] = []
    for sc in summary.values():
        keys += [k for k in sc if k not in keys and k.split("@")[0] != baseline]
    out: dict[str, dict[str, Any]] = {}
    for k in keys:
        out[k] = {}
        for m in OVERVIEW_METRICS:
            p = [sc[k][m]["pct_vs_baseline"] for sc in summary.values() if k in sc]
            p = [x for x in p if math.isfinite(x)]
            out[k][m] = {"mean_pct": float(np.mean(p)) if p else math.nan,
                         "median_pct": float(np.median(p)) if p else math.nan,
                         "wins": int(sum(x < 0 for x in p)), "n": len(p)}
        if any(HEADROOM in sc.get(k, {}) for sc in summary.values()):
            h = [sc[k][HEADROOM]["mean"] for sc in summary.values() if HEADROOM in sc.get(k, {})]
            h = [x for x in h if x is not None and math.isfinite(x)]
            out[k][HEADROOM] = {"mean": float(np.mean(h)) if h else math.nan,
                                "median": float(np.median(h)) if h else math.nan, "n": len(h)}
    return out


def overview_table(ov: Mapping[str, Mapping[str, Any]], baseline: str) -> str:
    cols = list(OVERVIEW_METRICS)
    hr = any(HEADROOM in v for v in ov.values())
    head = ["agent", "damper"] + [_DISPLAY[m][0].split(" [")[0] for m in cols] + (["headroom"] if hr else [])
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join(["---"] * 2 + ["--:"] * (len(cols) + hr)) + "|"]
    best = {}
    for m in cols:
        vals = {k: v[m]["mean_pct"] for k, v in ov.items() if math.isfinite(v[m]["mean_pct"])}
        best[m] = min(vals.values()) if vals else math.nan
    for k, v in ov.items():
        label, damper = k.rsplit("@", 1)
        cells = [label, damper]
        for m in cols:
            s = v[m]
            txt = "–" if not math.isfinite(s["mean_pct"]) else f"{_pct(s['mean_pct'])[2:-2]}% ({s['wins']}/{s['n']})"
            if math.isfinite(s["mean_pct"]) and s["mean_pct"] == best[m]:
                txt = f"**{txt}**"
            cells.append(txt)
        if hr:
            h = v.get(HEADROOM, {}).get("mean", math.nan)
            cells.append("–" if h is None or not math.isfinite(h) else f"{h:.2f} ({v[HEADROOM]['n']})")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _public_extras(extras: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    """The cell extras for results.json: without the oracle's voltage sequences (they stay in
    the cells' JSON files)."""
    def strip(x: Any) -> Any:
        if isinstance(x, Mapping):
            return {k: strip(v) for k, v in x.items() if k not in ("voltages", "sweep")}
        if isinstance(x, list):
            return [strip(v) for v in x]
        return x

    return strip(dict(extras))


def _oracle_section(suite: Suite, extras: Mapping[str, Mapping[str, Any]]) -> list[str]:
    lines = ["| scenario | row | seed | a_w [m/s²] | passive a_w | tyre load | limit | starts (a_w; * converged, "
             "! infeasible) | best | iterations | wall [s] |",
             "|---|---|--:|--:|--:|--:|--:|---|---|--:|--:|"]
    n = 0
    for sc in suite.scenarios:
        for key, ex in extras.get(sc.label, {}).items():
            for r in ex.get("oracle", []):
                starts = ", ".join(f"{st['start']} {st['a_w']:.4f}{'*' if st['converged'] else ''}"
                                   f"{'' if st['feasible'] else '!'}" for st in r["starts"])
                its = sum(int(st["iterations"]) for st in r["starts"])
                lines.append(f"| {sc.label} | {key} | {r['seed']} | {r['a_w']:.4f} | {r['passive_a_w']:.4f} | "
                             f"{100 * r['tyre_load']:.2f} % | {100 * r['tyre_limit']:.2f} % | {starts} | "
                             f"{r['best_start']} | {its} | {r['wall_s']:.1f} |")
                n += 1
    if not n:
        return []
    return ["## Oracle solves", "",
            "Per reported seed: the clairvoyant optimum's a_w and r.m.s. dynamic tyre load ratio (limit: "
            "tyre_factor x the passive suspension's on the same road), the a_w reached from each start, the "
            "start kept, the L-BFGS-B iterations over all starts and the wall time (`qcar_env.oracle`).", "",
            *lines, ""]


def _passive_best_section(suite: Suite, extras: Mapping[str, Mapping[str, Any]]) -> list[str]:
    lines = ["| scenario | row | c* [N s/m] | a_w (validation) | passive a_w | tyre load | limit | feasible |",
             "|---|---|--:|--:|--:|--:|--:|---|"]
    seeds: list[int] = []
    for sc in suite.scenarios:
        for key, ex in extras.get(sc.label, {}).items():
            r = ex.get("passive_best")
            if not r:
                continue
            seeds = list(r["validation_seeds"])
            lines.append(f"| {sc.label} | {key} | {r['c_star']:.0f} | {r['a_w']:.4f} | {r['passive_a_w']:.4f} | "
                         f"{100 * r['tyre_load']:.2f} % | {100 * r['tyre_limit']:.2f} % | "
                         f"{'yes' if r['feasible'] else 'no'} |")
    if not seeds:
        return []
    return ["## Best passive damper", "",
            f"`passive_best`: the constant damping c* of least mean a_w over the validation seeds "
            f"{seeds[0]}..{seeds[-1]} ({len(seeds)}; never the reported seeds) with the mean r.m.s. tyre load "
            "ratio within the limit (tyre_factor x the passive suspension's there), per scenario; the reported "
            "seeds then ran on that damper. Validation-seed means:", "", *lines, ""]


def _markdown(suite: Suite, summary: Mapping[str, Any], config_hash: str, command: str,
              extras: Mapping[str, Mapping[str, Any]] | None = None) -> str:
    from qcar_env import __version__

    extras = extras or {}
    out = [f"# Benchmark `{suite.name}`", ""]
    if suite.description:
        out += [suite.description.strip(), ""]
    gains = f", gains setting `{suite.gains}`" if suite.gains else ""
    out += [f"Command: `{command}`", "",
            f"qcar {__version__}, config hash `{config_hash}`, seeds {suite.seeds[0]}..{suite.seeds[-1]} "
            f"({len(suite.seeds)}), baseline `{suite.baseline}`{gains}. Cells: mean ± 95 % t-interval over seeds "
            f"(scipy.stats.t; none for a single seed), (% vs baseline); best per column in "
            "**bold** (highest for `return`, lowest otherwise). Metrics after the scenario's skip time "
            "(ISO 2631-1 Wk filter over the whole record).", ""]
    if _oracle_labels(suite):
        out += [f"`headroom` = (a_w {suite.baseline} − a_w row) / (a_w {suite.baseline} − a_w oracle), from the "
                "means over the seeds of each row's a_w, against the oracle row on the row's damper (else the "
                "first oracle row): 1 is the clairvoyant optimum, 0 the baseline, negative worse than the "
                "baseline; the highest among the causal rows within the oracle's tyre limit in **bold**; † marks a "
                f"row whose mean r.m.s. tyre load exceeds that limit ({_tyre_factor(suite):g} x the "
                f"{suite.baseline}'s; such rows can exceed 1). The overview gives its mean over the scenarios "
                "(and over how many).", ""]
    out += ["## Overview", "",
            f"Change vs `{suite.baseline}` averaged over the scenarios (arithmetic mean of the per-scenario %), "
            f"and in brackets the number of scenarios where the row beat `{suite.baseline}`; best mean in **bold**.",
            "", overview_table(overview(summary, suite.baseline), suite.baseline), ""]
    for sc in suite.scenarios:
        env = _scenario_env(suite, sc)
        road = sc.road if isinstance(sc.road, str) else _dumps(sc.road, sort_keys=True)
        extra = f", env overrides {sc.env}" if sc.env else ""
        out += [f"## {sc.label}", "",
                f"Road `{road}`, {env.get('episode_seconds', 10.0)} s, skip {sc.skip:g} s{extra}.", "",
                summary_table(summary, sc.label), ""]
    out += _passive_best_section(suite, extras)
    out += _oracle_section(suite, extras)
    return "\n".join(out)


# --------------------------------------------------------------------------- figures
def _figure(w: float, h: float, nrows: int = 1, ncols: int = 1, **kw: Any) -> tuple[Any, Any]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False, **kw)
    return fig, axes


def _row_is_constant(suite: Suite, label: str) -> bool:
    row = next((r for r in suite.rows if r.label == label), None)
    if row is None:
        return False
    return bool(getattr(suite.agent(row), "constant", False))


def _plot_time_histories(suite: Suite, sc: Scenario, traces: Mapping[str, dict[str, np.ndarray]], path: Path) -> None:
    base = [k for k in traces if k.split("@")[0] == suite.baseline]
    const = [k for k in traces if k not in base and _row_is_constant(suite, k.rsplit("@", 1)[0])]
    ctrl = [k for k in traces if k not in base and k not in const]
    panels = [(t, g) for t, g in (("constant voltage / damper models", const), ("controllers", ctrl)) if g]
    if not panels:
        panels = [("", [])]
    fig, axes = _figure(9.0, 3.0 * len(panels), len(panels), 1, sharex=True)
    for ax, (title, keys) in zip(axes[:, 0], panels):
        for k in base:
            tr = traces[k]
            ax.plot(tr["t"], 1e3 * tr["z_s"], color="k", lw=1.4, label=k.replace("@", " @ "))
        for k in keys:
            tr = traces[k]
            ax.plot(tr["t"], 1e3 * tr["z_s"], lw=0.9, label=k.replace("@", " @ "))
        ax.set_ylabel("body displacement z_s [mm]")
        ax.set_title(f"{sc.label}: {title} (seed {suite.seeds[0]})", fontsize=10)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, ncol=2, loc="best")
    axes[-1, 0].set_xlabel("time [s]")
    _atomic_savefig(fig, path)


def _plot_improvement(suite: Suite, summary: Mapping[str, Any], path: Path, clip: float = 200.0) -> None:
    """Grouped bars of % vs the baseline per scenario (bars beyond ±``clip`` % are cut and labelled)."""
    metrics = ("wk_rms_body_acceleration", "rms_body_displacement", "rms_tyre_load_ratio")
    scen = [s.label for s in suite.scenarios]
    keys: list[str] = []
    for s in scen:
        for k in summary[s]:
            if k.split("@")[0] != suite.baseline and k not in keys:
                keys.append(k)
    fig, axes = _figure(max(8.0, 0.9 * len(scen) + 0.25 * len(keys)) + 2.5, 2.8 * len(metrics), len(metrics), 1,
                        sharex=True)
    width = 0.8 / max(1, len(keys))
    x = np.arange(len(scen))
    for ax, m in zip(axes[:, 0], metrics):
        for j, k in enumerate(keys):
            vals = np.array([summary[s].get(k, {}).get(m, {}).get("pct_vs_baseline", math.nan) for s in scen], float)
            xs = x - 0.4 + (j + 0.5) * width
            shown = np.clip(np.nan_to_num(vals, nan=0.0), -clip, clip)
            ax.bar(xs, shown, width, label=k.replace("@", " @ ") if ax is axes[0, 0] else None, color=f"C{j % 10}",
                   hatch="//" if j >= 10 else None)
            for xi, v in zip(xs, vals):
                if math.isfinite(v) and abs(v) > clip:
                    ax.text(xi, math.copysign(clip, v), f"{v:+.0f}", rotation=90, fontsize=6, ha="center",
                            va="top" if v > 0 else "bottom")
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_ylim(-105.0, clip * 1.05)
        ax.set_ylabel(f"{_DISPLAY[m][0].split(' [')[0]}\n% vs {suite.baseline}")
        ax.grid(True, axis="y", alpha=0.3)
    axes[0, 0].set_title(f"benchmark {suite.name}: change vs {suite.baseline} (negative = better; "
                         f"bars cut at ±{clip:g} %)", fontsize=10)
    axes[-1, 0].set_xticks(x, scen, rotation=30, ha="right", fontsize=8)
    fig.legend(loc="outside right upper", fontsize=7)
    _atomic_savefig(fig, path)


def _dampers_in_use(suite: Suite) -> dict[str, tuple[Any, float]]:
    """tag -> (damper params, v_max) of every MR damper the rows use (tag: the model name, with a
    parameter hash when one model appears with different parameters)."""
    found: dict[str, tuple[Any, float]] = {}
    for sc in suite.scenarios:
        for r in suite.rows:
            cfg = _cell_config(suite, r, sc, suite.agent(r))
            if cfg.damper.name != "passive":
                key = _dumps({"model": cfg.damper.name, **cfg.damper.__dict__, "v_max": cfg.voltage_max},
                             sort_keys=True)
                found.setdefault(key, (cfg.damper, cfg.voltage_max))
    names = [_damper_label(d) for d, _ in found.values()]
    return {(n if names.count(n) == 1 else f"{n}_{_hash(k)[:6]}"): (d, v)
            for n, (k, (d, v)) in zip(names, found.items())}


def _plot_hysteresis(damper: Any, v_max: float, amplitude: float, frequency: float, path: Path) -> None:
    from qcar_env.dampers import hysteresis, make_damper

    d = make_damper(damper)
    x, v, forces = hysteresis(d, amplitude, frequency, np.linspace(0.0, v_max, 3), last=1, samples_per_cycle=400)
    fig, axes = _figure(9.0, 3.6, 1, 2)
    for j, (u, f) in enumerate(forces.items()):
        axes[0, 0].plot(1e3 * x, 1e-3 * f, color=f"C{j}", label=f"{u:g} V")
        axes[0, 1].plot(v, 1e-3 * f, color=f"C{j}", label=f"{u:g} V")
    axes[0, 0].set_xlabel("displacement [mm]")
    axes[0, 1].set_xlabel("velocity [m/s]")
    for ax in axes[0]:
        ax.set_ylabel("force [kN]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"{d.name}: hysteresis on {1e3 * amplitude:g} mm, {frequency:g} Hz sine (last cycle)", fontsize=10)
    _atomic_savefig(fig, path)


# --------------------------------------------------------------------------- main entry
@dataclass
class BenchmarkResult:
    suite: Suite
    out_dir: Path
    rows: list[dict[str, Any]]
    summary: dict[str, Any]
    config_hash: str
    computed: int
    reused: int
    seconds: float
    #: scenario -> row key -> what the row's agent stored with its cell (oracle and passive_best reports)
    extras: dict[str, dict[str, dict[str, Any]]] = field(default_factory=dict)


def _check_out_dir(out: Path, config_hash: str) -> None:
    for name in ("config.json", "results.json"):
        p = out / name
        if p.exists():
            try:
                with open(p) as fh:
                    stored = json.load(fh).get("config_hash")
            except (OSError, ValueError):
                stored = None
            if stored != config_hash:
                raise ConfigMismatchError(
                    f"{str(p)!r} holds results of a different benchmark config (hash {stored} != {config_hash}); "
                    "use another --out or delete the folder")
    if (out / "results.csv").exists() and not (out / "config.json").exists():
        raise ConfigMismatchError(f"{str(out / 'results.csv')!r} has no stored config to check against; "
                                  "use another --out or delete it")


def run_benchmark(suite: Suite, out_dir: str | Path | None = None, *, progress: bool = True, figures: bool = True,
                  echo: Callable[[str], None] | None = print, command: str | None = None) -> BenchmarkResult:
    """Run (or resume) a suite into ``out_dir`` (default ``results/<suite>``) and write every output."""
    from qcar_env import __version__

    t_start = time.perf_counter()
    out = Path(out_dir) if out_dir is not None else Path("results") / suite.name
    resolved = suite.resolved()
    config_hash = _hash(resolved)
    _check_out_dir(out, config_hash)
    cells_dir = out / "cells"
    cells_dir.mkdir(parents=True, exist_ok=True)
    _atomic_write(out / "config.json", _dumps(_strict({"config_hash": config_hash, "version": __version__,
                                                       "config": resolved}), indent=1, allow_nan=False))
    command = command or f"qcar benchmark --suite {suite.name}"
    work = [(r, sc) for sc in suite.scenarios for r in suite.rows]
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(work), desc=f"benchmark {suite.name}", unit="cell", file=sys.stderr)
    rows: list[dict[str, Any]] = []
    traces: dict[str, dict[str, dict[str, np.ndarray]]] = {sc.label: {} for sc in suite.scenarios}
    extras: dict[str, dict[str, dict[str, Any]]] = {}
    computed = reused = 0
    try:
        for r, sc in work:
            damper = _damper_label(_cell_config(suite, r, sc, suite.agent(r)).damper)
            cid = _cell_id(r.label, damper, sc.label)
            chash = _hash({"config": config_hash, "cell": cid})
            extra: dict[str, Any] = {}
            got = _load_cell(cells_dir, cid, chash, extra)
            if got is None:
                got = run_cell(suite, r, sc, extra=extra)
                _save_cell(cells_dir, cid, chash, *got, extra=extra)
                computed += 1
            else:
                reused += 1
            cell_rows, trace = got
            rows.extend(cell_rows)
            traces[sc.label][f"{r.label}@{damper}"] = trace
            if extra:
                extras.setdefault(sc.label, {})[f"{r.label}@{damper}"] = extra
            if bar is not None:
                bar.set_postfix_str(cid[:40])
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    summary = summarize_results(rows, suite.baseline, oracle=_oracle_labels(suite), tyre_factor=_tyre_factor(suite))
    # outputs
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(CSV_COLUMNS), lineterminator="\n")
    w.writeheader()
    for row in rows:
        w.writerow({k: row[k] for k in CSV_COLUMNS})
    _atomic_write(out / "results.csv", buf.getvalue())
    _atomic_write(out / "results.md", _markdown(suite, summary, config_hash, command, extras))
    seconds = time.perf_counter() - t_start
    _atomic_write(out / "results.json", _dumps(_strict({
        "config_hash": config_hash, "version": __version__, "suite_source": suite.source, "command": command,
        "config": resolved, "seconds": seconds, "cells_computed": computed, "cells_reused": reused,
        "summary": summary, "overview": overview(summary, suite.baseline), "extras": _public_extras(extras)}),
        indent=1, allow_nan=False))
    if figures:
        for sc in suite.scenarios:
            _plot_time_histories(suite, sc, traces[sc.label], out / f"fig_{_slug(sc.label)}.png")
        _plot_improvement(suite, summary, out / "improvement.png")
        for tag, (damper, v_max) in _dampers_in_use(suite).items():
            _plot_hysteresis(damper, v_max, suite.hysteresis["amplitude"], suite.hysteresis["frequency"],
                             out / f"hysteresis_{_slug(tag)}.png")
    seconds = time.perf_counter() - t_start
    if echo is not None:
        for sc in suite.scenarios:
            echo(f"\n== {suite.name} / {sc.label}  (mean over {len(suite.seeds)} seeds; (% vs {suite.baseline}); "
                 "* best)")
            echo(_terminal_table(summary, sc.label))
        echo(f"\n{len(work)} cells ({computed} run, {reused} reused) in {seconds:.1f} s -> {out}/results.md")
    return BenchmarkResult(suite, out, rows, summary, config_hash, computed, reused, seconds, extras)


# --------------------------------------------------------------------------- CLI
def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--suite", default="default",
                        help=f"suite name in configs/benchmark ({', '.join(suite_names())}) or a YAML file "
                             "(default: default)")
    parser.add_argument("--seeds", type=int, default=None, help="number of seeds (default: the suite's)")
    parser.add_argument("--first-seed", type=int, default=None, help="first seed (default: the suite's, usually 0)")
    parser.add_argument("--out", default=None, help="output folder (default: results/<suite>)")
    parser.add_argument("--agents", default=None,
                        help="comma-separated agents, e.g. passive,skyhook_onoff,fixed_5v@bingham "
                             f"(default: the suite's); registered: {', '.join(ctl.agent_names())}")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    suite = load_suite(args.suite, seeds=args.seeds, first_seed=args.first_seed, agents=args.agents)
    parts = ["qcar benchmark", f"--suite {args.suite}"]
    if args.seeds is not None:
        parts.append(f"--seeds {args.seeds}")
    if args.first_seed is not None:
        parts.append(f"--first-seed {args.first_seed}")
    if args.agents:
        parts.append(f"--agents {args.agents}")
    if args.out:
        parts.append(f"--out {args.out}")
    run_benchmark(suite, args.out, progress=not args.no_progress, figures=not args.no_figures,
                  command=" ".join(parts))
    return 0
