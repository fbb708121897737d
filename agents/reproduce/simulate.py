"""The reproduction's time-domain runs through the env's compiled kernel: the plan of batched
rollouts reduced to row measures (:func:`simulate_all`) and the frequency sweep."""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from .measures import row_measures
from .paper import (ALL_DAMPERS, CONTROL_DT, EXCITATIONS, SIM_DT, SWEEP_DURATION, SWEEP_FREQS, SWEEP_TAIL, VOLTAGE,
                    plan, sweep_tasks)

__all__ = ["progress_bar", "simulate_all", "frequency_sweep"]


def frequency_sweep(wirings: Sequence[str], bar: Any = None) -> dict[str, Any]:
    """Steady-state body amplitude ratio |z_s| / 0.075 m under 0.075 m road sines (half the
    peak-to-peak over the last 5 s of 30 s), per wiring and damper, from the kernel."""
    from qcar_env.config import EnvConfig
    from qcar_env.simulation import rollout

    out: dict[str, Any] = {"freqs_hz": list(SWEEP_FREQS), "duration": SWEEP_DURATION, "tail": SWEEP_TAIL,
                           "ratio": {w: {d: [] for d in ALL_DAMPERS} for w in wirings}}
    for task in sweep_tasks(wirings):
        if bar is not None:
            bar.set_postfix_str(f"sweep {task.wiring} {task.damper}", refresh=False)
        cfg = EnvConfig.from_dict(damper=task.damper_spec, damper_input=task.wiring, sim_dt=task.sim_dt,
                                  control_dt=CONTROL_DT, episode_seconds=SWEEP_DURATION)
        tr = rollout(cfg, VOLTAGE, seeds=list(range(len(task.roads))), roads=[r.road for r in task.roads],
                     duration=SWEEP_DURATION)
        sel = tr.t[0] >= SWEEP_DURATION - SWEEP_TAIL
        z = tr.z_s[:, sel]
        out["ratio"][task.wiring][task.damper] += list(0.5 * (z.max(axis=1) - z.min(axis=1)) / 0.075)
        del tr
        if bar is not None:
            bar.update(1)
    out["peak_hz"] = {w: {d: SWEEP_FREQS[int(np.argmax(r))] for d, r in v.items()} for w, v in out["ratio"].items()}
    out["ratio_at_2.1"] = {w: {d: float(np.interp(2.1, SWEEP_FREQS, r)) for d, r in v.items()}
                           for w, v in out["ratio"].items()}
    return out


# --------------------------------------------------------------------------- running
def progress_bar(total: int, enabled: bool, desc: str) -> Any:
    """A tqdm bar of ``total`` tasks (disabled unless ``enabled``)."""
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, disable=not enabled, unit="task", leave=False)


def simulate_all(wirings: Sequence[str], duration: float, n_seeds: int, sensitivity: bool,
                 progress: bool = True, bar: Any = None) -> tuple[dict, dict]:
    """Run the plan. Returns (measures, traces): measures[(wiring, damper, variant, excitation)] =
    list of row measures; traces[(wiring, damper, excitation)] = (t, z_s, road) of the first seed."""
    from qcar_env.config import EnvConfig
    from qcar_env.roads.spec import resolve
    from qcar_env.simulation import rollout

    step = resolve(EXCITATIONS["step"]["scenario"])
    tasks = plan(wirings, n_seeds, sensitivity)
    measures: dict[tuple[str, str, str, str], list[dict[str, float]]] = {}
    traces: dict[tuple[str, str, str], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
    own = bar is None
    if own:
        bar = progress_bar(len(tasks), progress, "reproduce")
    for task in tasks:
        bar.set_postfix_str(f"{task.wiring} {task.damper} {task.variant}", refresh=False)
        cfg = EnvConfig.from_dict(damper=task.damper_spec, damper_input=task.wiring, sim_dt=task.sim_dt,
                                  control_dt=CONTROL_DT, episode_seconds=duration)
        tr = rollout(cfg, VOLTAGE, seeds=list(range(len(task.roads))), roads=[r.road for r in task.roads],
                     duration=duration)
        t = tr.t[0]
        for i, road in enumerate(task.roads):
            variant = task.variant if task.variant != "base" else road.variant
            meas = row_measures(t, tr.z_s[i], tr.travel[i], road.excitation, step["t0"], step["height"], duration)
            measures.setdefault((task.wiring, task.damper, variant, road.excitation), []).append(meas)
            key = (task.wiring, task.damper, road.excitation)
            if variant == "base" and task.sim_dt == SIM_DT and key not in traces:
                traces[key] = (t.copy(), tr.z_s[i].copy(), tr.road[i].copy())
        del tr
        bar.update(1)
    if own:
        bar.close()
    return measures, traces

