"""The env of a benchmark cell (one row on one scenario): the scenario's env arguments with their
``config:`` files expanded, the row's damper, the observation every row shares, the road."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Iterable, Mapping

from qcar_env.config import DEFAULT_OBSERVATION, OBSERVABLE, EnvConfig, load_config

if TYPE_CHECKING:  # (suite imports this module)
    from .suite import Row, Scenario, Suite

__all__ = ["damper_label", "env_files", "scenario_env", "observation_union", "vehicle_label", "cell_config",
           "resolve_rows", "step_time"]


def damper_label(damper: Any) -> str:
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


def env_files(suite: Suite) -> dict[str, Any]:
    """path -> content of every ``config:`` file the suite's and its scenarios' envs name."""
    paths = [e["config"] for e in [suite.env, *(sc.env for sc in suite.scenarios)] if e.get("config") is not None]
    return {str(p): _config_file(p) for p in dict.fromkeys(paths)}


def scenario_env(suite: Suite, sc: Scenario) -> dict[str, Any]:
    """The scenario's env arguments, with every ``config:`` file expanded: the suite's file < the
    suite's keys < the scenario's file < the scenario's keys."""
    return _expand_env(_expand_env({}, suite.env), sc.env)


def _row_damper(row: Row, agent: Any, base_damper: Any) -> Any:
    """The damper a row runs on: the agent's own, else the row's ``@damper``, else the env's
    (``bouc_wen`` where none is given)."""
    own = getattr(agent, "damper", None)
    if own is not None:
        if row.damper is not None and _damper_name(row.damper) != _damper_name(own):
            raise ValueError(f"agent {row.agent!r} always runs on damper {own!r}; it cannot use @{row.damper}")
        return own
    if row.damper is not None:
        return row.damper
    return base_damper if base_damper is not None else "bouc_wen"


def _agent_signals(agent: Any, cfg: EnvConfig) -> tuple[str, ...]:
    """The signals an agent reads on ``cfg`` (``signals_for(cfg)`` or ``signals``), checked."""
    f = getattr(agent, "signals_for", None)
    sig = f(cfg) if callable(f) else getattr(agent, "signals", ())
    for s in sig:
        if s not in OBSERVABLE:
            raise ValueError(f"agent {getattr(agent, 'name', agent)!r} reads unknown signal {s!r}; "
                             f"valid signals: {list(OBSERVABLE)}")
    return tuple(sig)


def observation_union(env: Mapping[str, Any], agents: Iterable[Any]) -> tuple[str, ...]:
    """Union of the signals every agent reads on ``env`` and of the env's own observation and
    noisy signals (DEFAULT_OBSERVATION first, then OBSERVABLE order)."""
    probe = EnvConfig.from_dict({k: v for k, v in env.items() if k not in ("observation", "obs_noise")})
    need: set[str] = set(env.get("observation") or DEFAULT_OBSERVATION)
    need |= set((env.get("obs_noise") or {}).keys())
    for agent in agents:
        need |= set(_agent_signals(agent, probe))
    base = list(env.get("observation") or DEFAULT_OBSERVATION)
    return tuple(base + [s for s in OBSERVABLE if s in need and s not in base])


def vehicle_label(v: Any) -> str:
    """The vehicle column: the preset name ("eshkabilov" by default), "<preset>*" with overrides."""
    if v is None:
        return "eshkabilov"
    if isinstance(v, str):
        return v
    if isinstance(v, Mapping):
        extra = [k for k in v if k != "preset"]
        return str(v.get("preset", "eshkabilov")) + ("*" if extra else "")
    return "custom"


def cell_config(suite: Suite, row: Row, sc: Scenario, agent: Any) -> EnvConfig:
    """A cell's env: the scenario's, on the row's damper, observing what every row reads, and
    with the road preview that the row's agent needs (its ``preview`` look-ahead times; the
    preview changes the observation only, not the physics)."""
    env = scenario_env(suite, sc)
    env["damper"] = _row_damper(row, agent, env.get("damper"))
    env["observation"] = list(suite.observation(sc))
    env["road"] = sc.road
    preview = getattr(agent, "preview", None)
    if preview is not None:
        env["preview"] = list(preview)
    return EnvConfig.from_dict(env)


def resolve_rows(suite: Suite) -> None:
    """Validate rows: unique (label, damper) and every agent binds on every scenario."""
    seen: set[tuple[str, str]] = set()
    for sc in suite.scenarios:
        for r in suite.rows:
            agent = r.make()
            cfg = cell_config(suite, r, sc, agent)
            agent.bind(list(cfg.obs_names), cfg)
            if sc is suite.scenarios[0]:
                key = (r.label, damper_label(cfg.damper))
                if key in seen:
                    raise ValueError(f"row {r.label}@{key[1]} appears twice; give one a 'label'")
                seen.add(key)


def step_time(spec: Mapping[str, Any]) -> float | None:
    """The time of a road's step or obstacle (where the settling time starts), None for others."""
    kind = spec.get("kind")
    if kind == "step":
        return float(spec["t0"])
    if kind in ("bump", "pothole", "speed_hump"):
        return float(spec["position"]) / float(spec["speed"])
    return None
