"""The paper's setup and the rollouts that reproduce it: the four MR models and the passive
reference, the five road excitations, the simulation settings, the sensitivity variants of the
choices the paper leaves open, and the plan of batched rollouts (:func:`plan`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

__all__ = ["MODELS", "ALL_DAMPERS", "LABELS", "COLORS", "WIRING_LABELS", "VOLTAGE", "SEED_BASE", "ALT_SEED_BASE",
           "DEFAULT_DURATION", "DEFAULT_SEEDS", "SIM_DT", "CONTROL_DT", "MAX_BATCH", "EXCITATIONS", "SENSITIVITY",
           "SWEEP_FREQS", "SWEEP_DURATION", "SWEEP_TAIL", "HYST_AMPLITUDE", "HYST_FREQUENCY", "HYST_VOLTAGES",
           "BatchRoad", "Task", "parse_wiring", "excitation_road", "plan", "sweep_tasks"]

#: the paper's four MR models (kernel damper names) and the passive reference, eq. (1)
MODELS: tuple[str, ...] = ("bingham", "dahl", "lugre", "bouc_wen")
ALL_DAMPERS: tuple[str, ...] = ("passive",) + MODELS
LABELS: dict[str, str] = {"passive": "passive", "bingham": "Bingham", "dahl": "Dahl", "lugre": "LuGre",
                          "bouc_wen": "Bouc-Wen"}
COLORS: dict[str, str] = {"passive": "0.45", "bingham": "tab:blue", "dahl": "tab:orange", "lugre": "tab:green",
                          "bouc_wen": "tab:red"}
WIRING_LABELS: dict[str, str] = {"relative": "relative wiring (physical: damper on z_s - z_u)",
                                 "sprung": "sprung wiring (paper's Simulink: damper on z_s)"}

#: the paper's voltage for all four models (Tables 3 and 5; Tables 2 and 4 are read as 5 V values)
VOLTAGE = 5.0
#: road seeds of the random excitations: SEED_BASE, SEED_BASE + 1, ... (one row per seed)
SEED_BASE = 2024
#: seeds of the alternative noise realisations in the sensitivity study
ALT_SEED_BASE = 3024
DEFAULT_DURATION = 20.0
DEFAULT_SEEDS = 16
SIM_DT = 0.001
CONTROL_DT = 0.01
#: at most this many roads per batched rollout (bounds the memory of the recorded signals)
MAX_BATCH = 20

#: excitation key -> (road spec, random?, label). Specs start from the core's scenarios
#: (qcar_env.roads.spec.SCENARIOS); random ones get an explicit seed per row.
EXCITATIONS: dict[str, dict[str, Any]] = {
    "noise": {"scenario": "paper_noise", "random": True,
              "label": "white noise (uniform, +-37.5 mm, 20 ms samples)", "figure": "10-11"},
    "step": {"scenario": "paper_step", "random": False,
             "label": "step 0.075 m at t = 1 s (10 ms half-cosine rise)", "figure": "12-13"},
    "sine_2.1": {"scenario": "paper_sine_2.1", "random": False,
                 "label": "sine 0.075 m, 2.1 Hz", "figure": "14-15"},
    "sine_20.8": {"scenario": "paper_sine_20.8", "random": False,
                  "label": "sine 0.075 m, 20.8 Hz", "figure": "16-17"},
    "sine_noise": {"scenario": "paper_sine_noise", "random": True,
                   "label": "sine 0.075 m, 20.8 Hz + Gaussian noise (sd 12.5 mm, 20 ms samples)",
                   "figure": "18-19"},
}


# --------------------------------------------------------------------------- simulation plan
@dataclass
class BatchRoad:
    """One road of a batched rollout: an excitation's road (one noise seed of a random one) in
    the base setup or a sensitivity variant."""
    excitation: str
    variant: str
    seed: int | None
    road: dict[str, Any]


@dataclass
class Task:
    """One batched rollout: a damper configuration under one wiring, several roads."""
    wiring: str
    damper: str
    variant: str                 # 'base' or a damper/numerics variant name
    damper_spec: Any
    sim_dt: float
    roads: list[BatchRoad] = field(default_factory=list)


def excitation_road(excitation: str, seed: int | None = None, **overrides: Any) -> dict[str, Any]:
    """The road spec of an excitation (its core scenario with ``overrides``; ``seed`` for a random one)."""
    from qcar_env.roads.spec import SCENARIOS

    spec = dict(SCENARIOS[EXCITATIONS[excitation]["scenario"]])
    spec.update(overrides)
    if EXCITATIONS[excitation]["random"]:
        spec["seed"] = int(seed)
    return spec


def _base_roads(n_seeds: int, seed_base: int = SEED_BASE, variant: str = "base",
                **overrides_by_exc: dict[str, Any]) -> list[BatchRoad]:
    roads = []
    for e, info in EXCITATIONS.items():
        ov = overrides_by_exc.get(e, {})
        if info["random"]:
            roads += [BatchRoad(e, variant, seed_base + i, excitation_road(e, seed_base + i, **ov))
                      for i in range(n_seeds)]
        else:
            roads.append(BatchRoad(e, variant, None, excitation_road(e, **ov)))
    return roads


def _gaussian_noise_road(seed: int) -> dict[str, Any]:
    """Gaussian white noise with sd 12.5 mm (+-3 sd = the paper's +-37.5 mm): the core's
    sine_noise road with a negligible (1 nm) sine, since white_noise samples uniformly."""
    return {"kind": "sine_noise", "amplitude": 1e-9, "frequency": 20.8, "noise_std": 0.0125,
            "sample_time": 0.02, "seed": int(seed)}


#: name -> (description, what it changes). Road variants replace the base roads of the named
#: excitations; damper/numerics variants re-run the named dampers; measure variants re-reduce
#: the base records.
SENSITIVITY: dict[str, dict[str, Any]] = {
    "step_rise_1ms": {"text": "step rise time 1 ms (base 10 ms)", "type": "road"},
    "step_rise_50ms": {"text": "step rise time 50 ms", "type": "road"},
    "noise_dt_0.01": {"text": "noise sample time 0.01 s (base 0.02 s), both noise roads", "type": "road"},
    "noise_dt_0.1": {"text": "noise sample time 0.1 s, both noise roads", "type": "road"},
    "noise_gaussian": {"text": "white-noise road Gaussian (sd 12.5 mm) instead of uniform +-37.5 mm", "type": "road"},
    "noise_seeds_alt": {"text": f"other noise realisations (seeds {ALT_SEED_BASE}...)", "type": "road"},
    "bingham_veps_1mm/s": {"text": "Bingham sgn smoothing v_eps = 1 mm/s (base 10 mm/s)", "type": "damper",
                           "damper": "bingham", "spec": {"model": "bingham", "v_eps": 0.001}},
    "bingham_veps_50mm/s": {"text": "Bingham sgn smoothing v_eps = 50 mm/s", "type": "damper",
                            "damper": "bingham", "spec": {"model": "bingham", "v_eps": 0.05}},
    "sim_dt_0.5ms": {"text": "integration step 0.5 ms (base 1 ms), all dampers", "type": "numerics"},
    "measure_raw_rms": {"text": "plain RMS of z_s (mean not removed)", "type": "measure"},
    "stationarity_per_seed": {"text": "stationarity index per seed (median), not of the seed ensemble",
                              "type": "measure"},
    "settle_band_1pct": {"text": "settling band +-1 % of the step (0.75 mm)", "type": "measure"},
    "settle_band_5pct": {"text": "settling band +-5 % of the step (3.75 mm)", "type": "measure"},
}


def _road_variant_roads(n_seeds: int) -> list[BatchRoad]:
    roads = []
    for name, tau in (("step_rise_1ms", 0.001), ("step_rise_50ms", 0.05)):
        roads.append(BatchRoad("step", name, None, excitation_road("step", rise_time=tau)))
    for name, st in (("noise_dt_0.01", 0.01), ("noise_dt_0.1", 0.1)):
        for e in ("noise", "sine_noise"):
            roads += [BatchRoad(e, name, SEED_BASE + i, excitation_road(e, SEED_BASE + i, sample_time=st))
                      for i in range(n_seeds)]
    roads += [BatchRoad("noise", "noise_gaussian", SEED_BASE + i, _gaussian_noise_road(SEED_BASE + i))
              for i in range(n_seeds)]
    for e in ("noise", "sine_noise"):
        roads += [BatchRoad(e, "noise_seeds_alt", ALT_SEED_BASE + i, excitation_road(e, ALT_SEED_BASE + i))
                  for i in range(n_seeds)]
    return roads


def plan(wirings: Sequence[str], n_seeds: int, sensitivity: bool) -> list[Task]:
    """The batched rollouts to run (each at most MAX_BATCH roads)."""
    tasks: list[Task] = []

    def add(wiring, damper, variant, spec, sim_dt, roads):
        for k in range(0, len(roads), MAX_BATCH):
            tasks.append(Task(wiring, damper, variant, spec, sim_dt, roads[k:k + MAX_BATCH]))

    for w in wirings:
        for d in ALL_DAMPERS:
            roads = _base_roads(n_seeds)
            if sensitivity:
                roads += _road_variant_roads(n_seeds)
            add(w, d, "base", d, SIM_DT, roads)
        if sensitivity:
            for name, v in SENSITIVITY.items():
                if v["type"] == "damper":
                    add(w, v["damper"], name, v["spec"], SIM_DT, _base_roads(n_seeds, variant=name))
            for d in ALL_DAMPERS:
                add(w, d, "sim_dt_0.5ms", d, SIM_DT / 2, _base_roads(n_seeds, variant="sim_dt_0.5ms"))
    return tasks


# --------------------------------------------------------------------------- frequency sweep
#: sine frequencies [Hz] of the frequency-response sweep (0.075 m amplitude, as the paper's sines)
SWEEP_FREQS: tuple[float, ...] = tuple(float(f) for f in np.round(np.arange(0.5, 4.0001, 0.125), 4))
SWEEP_DURATION = 30.0
SWEEP_TAIL = 5.0


def sweep_tasks(wirings: Sequence[str]) -> list[Task]:
    """The batched rollouts of the frequency sweep: every damper under every wiring on the sweep's sines."""
    tasks = []
    roads = [BatchRoad("sweep", "sweep", None, {"kind": "sine", "amplitude": 0.075, "frequency": f})
             for f in SWEEP_FREQS]
    for w in wirings:
        for d in ALL_DAMPERS:
            for k in range(0, len(roads), MAX_BATCH):
                tasks.append(Task(w, d, "sweep", d, SIM_DT, roads[k:k + MAX_BATCH]))
    return tasks


# --------------------------------------------------------------------------- hysteresis stroke
#: the prescribed damper stroke of the hysteresis loops (cf. the paper's fig. 3): amplitude [m], frequency [Hz]
HYST_AMPLITUDE = 0.05
HYST_FREQUENCY = 2.1
HYST_VOLTAGES = (0.0, 2.5, 5.0)
HYST_VOLTAGES_TXT = tuple(f"{u:g} V" for u in HYST_VOLTAGES)


def parse_wiring(w: str) -> tuple[str, ...]:
    """The wirings of a ``--wiring`` value: ``relative``, ``sprung`` or ``both``."""
    if w == "both":
        return ("relative", "sprung")
    if w not in ("relative", "sprung"):
        raise ValueError(f"unknown wiring {w!r}; valid: ['relative', 'sprung', 'both']")
    return (w,)

