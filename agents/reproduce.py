"""``qcar reproduce``: re-run the paper's section-4 simulations and check each of its claims.

Eshkabilov, "Modeling and simulation of non-linear and hysteresis behavior of magneto-rheological
dampers in the example of quarter-car model" (Dynamics & Control Lab, Tashkent) compares
the passive suspension, eq. (1), with the semi-active one, eq. (2), where U_c is one of four MR
damper models (Bingham, Dahl, LuGre, Bouc-Wen) at 5 V with the parameters of Tables 1-5, on five
road excitations (white noise, a 0.075 m step, 0.075 m sines at 2.1 and 20.8 Hz, the 20.8 Hz sine
plus Gaussian noise). This module

1. simulates every (wiring, damper, road) combination with :func:`qcar_env.simulation.rollout`
   (the env's compiled kernel; one batched rollout per damper configuration, the roads and noise
   seeds as the batch),
2. reduces each body-displacement record to the measures defined in :data:`DEFINITIONS`,
3. turns the paper's six claims (C1-C6, :data:`CLAIMS`) into numeric checks with the thresholds
   of :data:`THRESHOLDS` and a verdict from :func:`verdict` (never written by hand),
4. re-evaluates all verdicts under the choices the paper leaves open (:data:`SENSITIVITY`) and
   explains the failures from the physics (small-amplitude modes of the kernel's linearised
   right-hand side, a 0.5-4 Hz sine sweep, the hysteresis loops' force levels),
5. writes ``claims.md``, ``claims.json`` and PNG figures (body displacement vs time in the
   spirit of figures 10-19, hysteresis loops like figure 3, a summary chart, the sweep).

See ``docs/reproduction.md`` for the results and the discussion.

``python -m agents.cli reproduce --out results/reproduce`` or ``qcar reproduce``. Programmatic:
:func:`reproduce` returns the same data as ``claims.json``.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

__all__ = [
    "MODELS", "ALL_DAMPERS", "EXCITATIONS", "THRESHOLDS", "DEFINITIONS", "CLAIMS", "SENSITIVITY",
    "verdict", "is_better", "much_better", "slightly_better", "slightly_poorer", "about", "under",
    "is_stable", "within_band", "evaluate_claims", "linear_modes", "reproduce", "add_arguments", "run",
]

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

#: thresholds of the verdict rules (all documented in claims.md)
THRESHOLDS: dict[str, float] = {
    "skip": 2.0,            # s: start of the evaluation window of noise/sine records
    "window": 2.0,          # s: length of the two stationarity windows at the end of the record
    "tie": 0.02,            # RMS within +-2 % of each other: a tie (neither better nor poorer)
    "much": 0.25,           # "much more damping": RMS at least 25 % lower
    "slight": 0.25,         # "slightly better/poorer": RMS differs by more than 0 and at most 25 %
    "about": 0.25,          # "about T s": within +-25 % of T
    "fast": 2.0,            # s: "in less than 2 seconds"
    "settle_band": 0.02,    # settling band: +-2 % of the step height (1.5 mm)
    "band_20_8": 0.005,     # m: the paper's "+-5 mm" steady-state range at 20.8 Hz
    "stable": 0.25,         # stationary if the last-window RMS is within a factor 1.25 of the previous one
    "partly": 0.5,          # 'partly' when at least this fraction of a claim's checks pass
}

DEFINITIONS: dict[str, str] = {
    "rms": "RMS body displacement [mm]. Noise and sine roads: RMS of z_s - mean(z_s) over t >= skip "
           "(2 s) to the end of the record (the mean is removed because the sprung wiring anchors the body "
           "at its initial height r(0), a static offset, not vibration). Step: RMS of z_s - z_final over "
           "t >= t0 (the step time), z_final = mean of the last 10 % of the record.",
    "rms_raw": "plain RMS of z_s over t >= skip (sensitivity only).",
    "peak": "max |z_s| over t >= skip [mm] (step: overshoot max(z_s) - z_final over t >= t0).",
    "settling_time": "step: time after t0 from which |z_s - z_final| <= 0.02 * 0.075 m = 1.5 mm for the rest "
                     "of the record (qcar_env.metrics.settling_time, absolute band); null/inf = not settled.",
    "stationarity": "|ln(RMS_last / RMS_prev)|, RMS_last and RMS_prev the seed-ensemble RMS of z_s - mean(z_s) "
                    "(mean over t >= skip, per seed) in the last and the previous `window` seconds of the record "
                    "(mean squares averaged over the noise seeds, then the square root); a model 'reaches a stable "
                    "steady state' when this is <= ln(1 + stable), i.e. its response statistics no longer change "
                    "at the end of the record.",
    "stationarity_per_seed": "median over seeds of the same index computed per seed (sensitivity only: one 2 s "
                             "window of a lightly damped, noise-driven response fluctuates by tens of percent).",
    "wander": "RMS of the 1 s moving average of z_s - mean(z_s) over t >= skip [mm] (slow drift of the level; "
              "information only).",
    "seed_average": "random roads: every measure is the mean over the noise seeds (stationarity: see above).",
}


# --------------------------------------------------------------------------- verdict rules
def verdict(passed: Sequence[bool], partly: float = THRESHOLDS["partly"]) -> str:
    """'holds' if every check passes, 'partly' if at least a fraction ``partly`` do,
    otherwise 'does not hold'."""
    passed = [bool(p) for p in passed]
    if not passed:
        raise ValueError("a claim needs at least one check")
    k = sum(passed)
    if k == len(passed):
        return "holds"
    if k >= partly * len(passed):
        return "partly"
    return "does not hold"


def is_better(a: float, b: float, tie: float = THRESHOLDS["tie"]) -> bool:
    """a outperforms b: a lower measure by more than a tie, a < (1 - tie) b."""
    return bool(math.isfinite(a) and math.isfinite(b) and a < (1.0 - tie) * b)


def much_better(a: float, b: float, much: float = THRESHOLDS["much"]) -> bool:
    """a is 'much' better than b: a <= (1 - much) b."""
    return bool(math.isfinite(a) and math.isfinite(b) and a <= (1.0 - much) * b)


def slightly_better(a: float, b: float, slight: float = THRESHOLDS["slight"], tie: float = THRESHOLDS["tie"]) -> bool:
    """a is 'slightly' better than b: (1 - slight) b <= a < (1 - tie) b."""
    return bool(math.isfinite(a) and math.isfinite(b) and (1.0 - slight) * b <= a < (1.0 - tie) * b)


def slightly_poorer(a: float, b: float, slight: float = THRESHOLDS["slight"], tie: float = THRESHOLDS["tie"]) -> bool:
    """a is 'slightly' poorer than b: (1 + tie) b < a <= (1 + slight) b."""
    return bool(math.isfinite(a) and math.isfinite(b) and (1.0 + tie) * b < a <= (1.0 + slight) * b)


def about(x: float, target: float, tol: float = THRESHOLDS["about"]) -> bool:
    """x is 'about' target: |x - target| <= tol * target."""
    return bool(math.isfinite(x) and abs(x - target) <= tol * abs(target))


def under(x: float, limit: float) -> bool:
    """x < limit (finite)."""
    return bool(math.isfinite(x) and x < limit)


def within_band(peak_value: float, band: float) -> bool:
    """peak |z| <= band."""
    return bool(math.isfinite(peak_value) and peak_value <= band)


def is_stable(index: float, stable: float = THRESHOLDS["stable"]) -> bool:
    """Stationary response: the stationarity index |ln(RMS_last/RMS_prev)| <= ln(1 + stable)."""
    return bool(math.isfinite(index) and index <= math.log1p(stable))


# --------------------------------------------------------------------------- claims
@dataclass(frozen=True)
class Claim:
    id: str
    paper: str
    rule: str
    checks: Callable[[Mapping[str, Mapping[str, Mapping[str, float]]], Mapping[str, float]], list[dict[str, Any]]]


def _check(name: str, value: float, rule: str, passed: bool, unit: str = "") -> dict[str, Any]:
    return {"check": name, "value": float(value), "unit": unit, "rule": rule, "passed": bool(passed)}


def _c1(m, th):
    out = []
    for e in EXCITATIONS:
        for d in MODELS:
            r = m[d][e]["rms"] / m["passive"][e]["rms"]
            out.append(_check(f"{d}@{e}", r, f"< {1 - th['tie']:.2f}",
                              is_better(m[d][e]["rms"], m["passive"][e]["rms"], th["tie"]), "x passive"))
    return out


def _c2(m, th):
    out = []
    for a in ("bingham", "bouc_wen"):
        for b in ("dahl", "lugre"):
            ra, rb = m[a]["noise"]["rms"], m[b]["noise"]["rms"]
            out.append(_check(f"{a}/{b}", ra / rb, f"<= {1 - th['much']:.2f}", much_better(ra, rb, th["much"])))
    return out


def _c3(m, th):
    ts = {d: m[d]["step"]["settling_time"] for d in MODELS}
    fast = th["fast"]
    tol = th["about"]
    return [
        _check("lugre", ts["lugre"], f"< {fast:g} s", under(ts["lugre"], fast), "s"),
        _check("bouc_wen", ts["bouc_wen"], f"< {fast:g} s", under(ts["bouc_wen"], fast), "s"),
        _check("bingham", ts["bingham"], f"8 s +-{tol:.0%}", about(ts["bingham"], 8.0, tol), "s"),
        _check("dahl", ts["dahl"], f"13 s +-{tol:.0%}", about(ts["dahl"], 13.0, tol), "s"),
    ]


def _c4(m, th):
    e = "sine_2.1"
    bw = m["bouc_wen"][e]["rms"]
    p = m["passive"][e]["rms"]
    out = [_check(f"bouc_wen/{d}", bw / m[d][e]["rms"], f"< {1 - th['tie']:.2f}", is_better(bw, m[d][e]["rms"], th["tie"]))
           for d in ("bingham", "dahl", "lugre")]
    out += [_check(f"{d}/passive", m[d][e]["rms"] / p, f"in [{1 - th['slight']:.2f}, {1 - th['tie']:.2f})",
                   slightly_better(m[d][e]["rms"], p, th["slight"], th["tie"])) for d in ("bingham", "dahl", "lugre")]
    return out


def _c5(m, th):
    e = "sine_20.8"
    p = m["passive"][e]["rms"]
    band = th["band_20_8"]
    out = [_check(f"{d}/passive", m[d][e]["rms"] / p, f"< {1 - th['tie']:.2f}", is_better(m[d][e]["rms"], p, th["tie"]))
           for d in MODELS]
    out += [_check(f"{d} peak", 1e3 * m[d][e]["peak"], f"<= {1e3 * band:g} mm", within_band(m[d][e]["peak"], band),
                   "mm") for d in MODELS]
    bw = m["bouc_wen"][e]["rms"]
    out += [_check(f"bouc_wen/{d}", bw / m[d][e]["rms"], f"in ({1 + th['tie']:.2f}, {1 + th['slight']:.2f}]",
                   slightly_poorer(bw, m[d][e]["rms"], th["slight"], th["tie"])) for d in ("bingham", "dahl", "lugre")]
    return out


def _c6(m, th):
    e = "sine_noise"
    lim = math.log1p(th["stable"])
    return [_check(f"{d} not stable", m[d][e]["stationarity"], f"> {lim:.3f}",
                   not is_stable(m[d][e]["stationarity"], th["stable"])) for d in ("bingham", "dahl")]


CLAIMS: tuple[Claim, ...] = (
    Claim("C1", "All four MR models outperform the passive suspension on all excitations (body displacement).",
          "20 checks: each model beats passive (RMS lower by more than a tie) on each of the 5 excitations.", _c1),
    Claim("C2", "White noise: Bingham and Bouc-Wen damp much more than Dahl and LuGre.",
          "4 checks: RMS(Bingham or Bouc-Wen) <= (1 - much) RMS(Dahl or LuGre), each pair.", _c2),
    Claim("C3", "Step 0.075 m: LuGre and Bouc-Wen settle in under 2 s, Bingham in about 8 s, Dahl in about 13 s.",
          "4 checks on the settling time: LuGre < 2 s, Bouc-Wen < 2 s, Bingham 8 s +- about, Dahl 13 s +- about.",
          _c3),
    Claim("C4", "Sine 2.1 Hz: Bouc-Wen outperforms all other models; the others are only slightly better than passive.",
          "6 checks: RMS Bouc-Wen < RMS of each other model (3); each other model slightly better than passive (3).",
          _c4),
    Claim("C5", "Sine 20.8 Hz: all models beat passive, reach a similar steady state within +-5 mm after about 2 s, "
          "and Bouc-Wen is slightly poorer than the other three.",
          "11 checks: each model's RMS < passive (4); peak |z_s| after 2 s <= 5 mm (4); Bouc-Wen slightly poorer "
          "than each other model (3).", _c5),
    Claim("C6", "Sine 20.8 Hz + noise: Bingham and Dahl do not reach a stable steady state.",
          "2 checks on the stationarity index: Bingham not stable, Dahl not stable (LuGre, Bouc-Wen and passive "
          "are reported for contrast, not counted).", _c6),
)


def evaluate_claims(metrics: Mapping[str, Mapping[str, Mapping[str, float]]],
                    thresholds: Mapping[str, float] | None = None) -> list[dict[str, Any]]:
    """Checks and verdict of every claim from aggregated measures ``metrics[damper][excitation]``
    (keys ``rms``, ``peak``, ``settling_time``, ``stationarity``; SI units, see :func:`aggregate`)."""
    th = dict(THRESHOLDS)
    th.update(thresholds or {})
    out = []
    for c in CLAIMS:
        checks = c.checks(metrics, th)
        out.append({"id": c.id, "paper": c.paper, "rule": c.rule, "checks": checks,
                    "passed": sum(ch["passed"] for ch in checks), "n_checks": len(checks),
                    "verdict": verdict([ch["passed"] for ch in checks], th["partly"])})
    return out


# --------------------------------------------------------------------------- simulation plan
@dataclass
class Row:
    """One road of a batched rollout."""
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
    rows: list[Row] = field(default_factory=list)


def _road(excitation: str, seed: int | None = None, **overrides: Any) -> dict[str, Any]:
    from qcar_env.roads.spec import SCENARIOS

    spec = dict(SCENARIOS[EXCITATIONS[excitation]["scenario"]])
    spec.update(overrides)
    if EXCITATIONS[excitation]["random"]:
        spec["seed"] = int(seed)
    return spec


def _base_rows(n_seeds: int, seed_base: int = SEED_BASE, variant: str = "base",
               **overrides_by_exc: dict[str, Any]) -> list[Row]:
    rows = []
    for e, info in EXCITATIONS.items():
        ov = overrides_by_exc.get(e, {})
        if info["random"]:
            rows += [Row(e, variant, seed_base + i, _road(e, seed_base + i, **ov)) for i in range(n_seeds)]
        else:
            rows.append(Row(e, variant, None, _road(e, **ov)))
    return rows


def _gaussian_noise_road(seed: int) -> dict[str, Any]:
    """Gaussian white noise with sd 12.5 mm (+-3 sd = the paper's +-37.5 mm): the core's
    sine_noise road with a negligible (1 nm) sine, since white_noise samples uniformly."""
    return {"kind": "sine_noise", "amplitude": 1e-9, "frequency": 20.8, "noise_std": 0.0125,
            "sample_time": 0.02, "seed": int(seed)}


#: name -> (description, what it changes). Road variants replace the base rows of the named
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


def _road_variant_rows(n_seeds: int) -> list[Row]:
    rows = []
    for name, tau in (("step_rise_1ms", 0.001), ("step_rise_50ms", 0.05)):
        rows.append(Row("step", name, None, _road("step", rise_time=tau)))
    for name, st in (("noise_dt_0.01", 0.01), ("noise_dt_0.1", 0.1)):
        for e in ("noise", "sine_noise"):
            rows += [Row(e, name, SEED_BASE + i, _road(e, SEED_BASE + i, sample_time=st)) for i in range(n_seeds)]
    rows += [Row("noise", "noise_gaussian", SEED_BASE + i, _gaussian_noise_road(SEED_BASE + i)) for i in range(n_seeds)]
    for e in ("noise", "sine_noise"):
        rows += [Row(e, "noise_seeds_alt", ALT_SEED_BASE + i, _road(e, ALT_SEED_BASE + i)) for i in range(n_seeds)]
    return rows


def plan(wirings: Sequence[str], n_seeds: int, sensitivity: bool) -> list[Task]:
    """The batched rollouts to run (each at most MAX_BATCH roads)."""
    tasks: list[Task] = []

    def add(wiring, damper, variant, spec, sim_dt, rows):
        for k in range(0, len(rows), MAX_BATCH):
            tasks.append(Task(wiring, damper, variant, spec, sim_dt, rows[k:k + MAX_BATCH]))

    for w in wirings:
        for d in ALL_DAMPERS:
            rows = _base_rows(n_seeds)
            if sensitivity:
                rows += _road_variant_rows(n_seeds)
            add(w, d, "base", d, SIM_DT, rows)
        if sensitivity:
            for name, v in SENSITIVITY.items():
                if v["type"] == "damper":
                    add(w, v["damper"], name, v["spec"], SIM_DT, _base_rows(n_seeds, variant=name))
            for d in ALL_DAMPERS:
                add(w, d, "sim_dt_0.5ms", d, SIM_DT / 2, _base_rows(n_seeds, variant="sim_dt_0.5ms"))
    return tasks


# --------------------------------------------------------------------------- measures
def _window_rms(t: np.ndarray, x: np.ndarray, a: float, b: float) -> float:
    sel = (t >= a - 1e-9) & (t < b - 1e-9)
    return float(np.sqrt(np.mean(x[sel] ** 2)))


def _stationarity(ms_last: float, ms_prev: float) -> float:
    """|ln(RMS_last / RMS_prev)| from the two windows' mean squares (inf for a zero window)."""
    if not (ms_last > 0 and ms_prev > 0):
        return 0.0 if ms_last == ms_prev else math.inf
    return float(abs(0.5 * math.log(ms_last / ms_prev)))


def row_measures(t: np.ndarray, z: np.ndarray, travel: np.ndarray, excitation: str, step_t0: float,
                 step_height: float, duration: float, thresholds: Mapping[str, float] = THRESHOLDS) -> dict[str, float]:
    """Every measure of one body-displacement record (SI units)."""
    from qcar_env.metrics import peak, rms, settling_time

    skip = min(thresholds["skip"], 0.5 * duration)
    k = int(np.searchsorted(t, skip - 1e-9))
    tk = t[k:]
    zz = z[k:]
    zc = zz - zz.mean()
    win = min(thresholds["window"], 0.5 * (duration - skip))
    t_end = t[-1] + 0.5 * (t[1] - t[0])
    last = (tk >= t_end - win - 1e-9)
    prev = (tk >= t_end - 2 * win - 1e-9) & ~last
    ms_last, ms_prev = float(np.mean(zc[last] ** 2)), float(np.mean(zc[prev] ** 2))
    n_avg = max(1, int(round(1.0 / (t[1] - t[0]))))
    if zc.size > n_avg:
        c = np.concatenate(([0.0], np.cumsum(zc)))
        moving = (c[n_avg:] - c[:-n_avg]) / n_avg
    else:
        moving = zc
    out = {
        "rms_ac": float(rms(zc)), "rms_raw": float(rms(zz)), "peak_raw": float(peak(zz)),
        "mean": float(zz.mean()), "rms_travel": float(rms(travel[k:])), "max_travel": float(peak(travel[k:])),
        "ms_last": ms_last, "ms_prev": ms_prev,
        "stationarity_seed": _stationarity(ms_last, ms_prev),
        "drift": float(np.mean(zz[last]) - np.mean(zz[prev])),
        "wander": float(np.sqrt(np.mean(moving ** 2))),
    }
    if excitation == "step":
        n_tail = max(1, int(math.ceil(0.1 * z.size)))
        z_final = float(np.mean(z[-n_tail:]))
        j = int(np.searchsorted(t, step_t0 - 1e-9))
        dev = z[j:] - z_final
        out["z_final"] = z_final
        out["rms_step"] = float(rms(dev))
        out["peak_step"] = float(np.max(dev))
        for name, band in (("settling_time", thresholds["settle_band"]), ("settling_time_1pct", 0.01),
                           ("settling_time_5pct", 0.05)):
            out[name] = float(settling_time(t, z, t0=step_t0, absolute_band=band * step_height))
    return out


def _primary(meas: Mapping[str, float], excitation: str, raw: bool = False, settle_key: str = "settling_time"
             ) -> dict[str, float]:
    """The measures the claims use, from one row's measures."""
    common = {"ms_last": meas["ms_last"], "ms_prev": meas["ms_prev"], "stationarity_seed": meas["stationarity_seed"],
              "wander": meas["wander"], "rms_travel": meas["rms_travel"]}
    if excitation == "step":
        return {"rms": meas["rms_step"], "peak": meas["peak_step"], "settling_time": meas[settle_key],
                "z_final": meas["z_final"], **common}
    return {"rms": meas["rms_raw"] if raw else meas["rms_ac"], "peak": meas["peak_raw"],
            "settling_time": math.nan, **common}


def aggregate(rows: Sequence[Mapping[str, float]], per_seed_stationarity: bool = False) -> dict[str, float]:
    """Seed aggregate: the mean of every measure over the rows (seeds), the median of the per-seed
    stationarity index, and ``stationarity`` = |ln(RMS_last/RMS_prev)| of the seed ensemble (mean
    squares averaged over seeds) or, with ``per_seed_stationarity``, the per-seed median."""
    out = {}
    for key in rows[0]:
        vals = np.array([r[key] for r in rows], dtype=float)
        out[key] = float(np.median(vals)) if key == "stationarity_seed" else float(np.mean(vals))
    if "ms_last" in out:
        out["stationarity"] = out["stationarity_seed"] if per_seed_stationarity else _stationarity(
            out["ms_last"], out["ms_prev"])
    return out


# --------------------------------------------------------------------------- linear analysis
def linear_modes(damper: str, wiring: str, voltage: float = VOLTAGE, eps: float = 1e-7) -> list[dict[str, float]]:
    """Small-amplitude modes about rest: eigenvalues of the Jacobian of the kernel's own
    right-hand side (``qcar_env.kernel.rhs_at``, central differences), oscillatory pairs only.

    Valid only for strokes where the damper is in its linear regime (Bingham |ż| << v_eps,
    Dahl stroke << 1/ρ, LuGre stroke << y_ss, Bouc-Wen |y| << sqrt(A/γ))."""
    from qcar_env.config import EnvConfig
    from qcar_env.linear import jacobian

    J = jacobian(EnvConfig.from_dict(damper=damper, damper_input=wiring), float(voltage), eps)
    lam = np.linalg.eigvals(J)
    lam = lam[np.imag(lam) > 1e-9]
    lam = lam[np.argsort(np.abs(lam))]
    return [{"f_n_hz": float(abs(x) / (2 * math.pi)), "f_d_hz": float(np.imag(x) / (2 * math.pi)),
             "zeta": float(-np.real(x) / abs(x))} for x in lam]


def physics_notes() -> dict[str, float]:
    """Numbers behind the physical explanations in claims.md (from the parameter tables)."""
    from qcar_env.dampers import BoucWenParams, DahlParams, LuGreParams, BinghamParams
    from qcar_env.params import VehicleParams

    v = VehicleParams()
    bw = BoucWenParams()
    alpha5 = bw.alpha_a + bw.alpha_b * VOLTAGE
    c05 = bw.c0a + bw.c0b * VOLTAGE
    k_bw = alpha5 * bw.a + bw.k0
    dahl = DahlParams()
    lg = LuGreParams()
    bg = BinghamParams()
    return {
        "bw_alpha_5V": alpha5, "bw_c0_5V": c05, "bw_small_stroke_stiffness": k_bw,
        "bw_y_saturation": math.sqrt(bw.a / (bw.gamma + bw.beta)),
        "bw_stiffness_over_ks": k_bw / v.k_s,
        "locked_mode_hz": math.sqrt(v.k_u / (v.m_s + v.m_u)) / (2 * math.pi),
        "passive_body_hz": math.sqrt(v.k_s * v.k_u / (v.k_s + v.k_u) / v.m_s) / (2 * math.pi),
        "dahl_friction_5V": dahl.k_wa + dahl.k_wb * VOLTAGE, "dahl_stroke": 1.0 / dahl.rho,
        "dahl_small_stroke_stiffness": (dahl.k_wa + dahl.k_wb * VOLTAGE) * dahl.rho,
        "lugre_sigma1": lg.sigma1, "lugre_y_ss_range": lg.f_c / lg.sigma0,
        "bingham_fc_5V": bg.fc_a + bg.fc_b * VOLTAGE, "bingham_small_velocity_damping": (bg.fc_a + bg.fc_b * VOLTAGE) / bg.v_eps,
        "critical_damping_body": 2 * math.sqrt(v.k_s * v.m_s),
        "sprung_bw_step_level": v.k_s * 0.075 / (v.k_s + k_bw),
    }


# --------------------------------------------------------------------------- frequency sweep
#: sine frequencies [Hz] of the frequency-response sweep (0.075 m amplitude, as the paper's sines)
SWEEP_FREQS: tuple[float, ...] = tuple(float(f) for f in np.round(np.arange(0.5, 4.0001, 0.125), 4))
SWEEP_DURATION = 30.0
SWEEP_TAIL = 5.0


def sweep_tasks(wirings: Sequence[str]) -> list[Task]:
    tasks = []
    rows = [Row("sweep", "sweep", None, {"kind": "sine", "amplitude": 0.075, "frequency": f}) for f in SWEEP_FREQS]
    for w in wirings:
        for d in ALL_DAMPERS:
            for k in range(0, len(rows), MAX_BATCH):
                tasks.append(Task(w, d, "sweep", d, SIM_DT, rows[k:k + MAX_BATCH]))
    return tasks


def frequency_sweep(wirings: Sequence[str], bar=None) -> dict[str, Any]:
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
        tr = rollout(cfg, VOLTAGE, seeds=list(range(len(task.rows))), roads=[r.road for r in task.rows],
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


HYST_AMPLITUDE = 0.05
HYST_FREQUENCY = 2.1
HYST_VOLTAGES = (0.0, 2.5, 5.0)
HYST_VOLTAGES_TXT = tuple(f"{u:g} V" for u in HYST_VOLTAGES)


def hysteresis_loops(damper: str, amplitude: float = HYST_AMPLITUDE, frequency: float = HYST_FREQUENCY,
                     voltages: Sequence[float] = HYST_VOLTAGES, cycles: int = 3, dt: float = 1e-4
                     ) -> tuple[np.ndarray, np.ndarray, dict[float, np.ndarray]]:
    """(z, dz/dt, {voltage: F}) over the last of ``cycles`` cycles of z = A sin(2 pi f t), from
    :func:`qcar_env.dampers.response` (the model's compiled right-hand side, states from zero)."""
    from qcar_env.dampers import hysteresis

    return hysteresis(damper, amplitude, frequency, voltages, cycles=cycles, last=1, dt=dt)


def hysteresis_peaks() -> dict[str, dict[str, float]]:
    """Peak |F_mr| [N] of each model over the hysteresis stroke, per voltage."""
    return {d: {f"{u:g} V": float(np.max(np.abs(f))) for u, f in hysteresis_loops(d)[2].items()} for d in MODELS}


# --------------------------------------------------------------------------- running
def _progress(total: int, enabled: bool, desc: str):
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, disable=not enabled, unit="task", leave=False)


def simulate_all(wirings: Sequence[str], duration: float, n_seeds: int, sensitivity: bool,
                 progress: bool = True, bar=None) -> tuple[dict, dict]:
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
        bar = _progress(len(tasks), progress, "reproduce")
    for task in tasks:
        bar.set_postfix_str(f"{task.wiring} {task.damper} {task.variant}", refresh=False)
        cfg = EnvConfig.from_dict(damper=task.damper_spec, damper_input=task.wiring, sim_dt=task.sim_dt,
                                  control_dt=CONTROL_DT, episode_seconds=duration)
        tr = rollout(cfg, VOLTAGE, seeds=list(range(len(task.rows))), roads=[r.road for r in task.rows],
                     duration=duration)
        t = tr.t[0]
        for i, row in enumerate(task.rows):
            variant = task.variant if task.variant != "base" else row.variant
            meas = row_measures(t, tr.z_s[i], tr.travel[i], row.excitation, step["t0"], step["height"], duration)
            measures.setdefault((task.wiring, task.damper, variant, row.excitation), []).append(meas)
            if variant == "base" and task.sim_dt == SIM_DT and (task.wiring, task.damper, row.excitation) not in traces:
                traces[(task.wiring, task.damper, row.excitation)] = (t.copy(), tr.z_s[i].copy(), tr.road[i].copy())
        del tr
        bar.update(1)
    if own:
        bar.close()
    return measures, traces


def _metrics_for(measures: Mapping, wiring: str, variant: str = "base", raw: bool = False,
                 settle_key: str = "settling_time", per_seed: bool = False) -> dict[str, dict[str, dict[str, float]]]:
    """metrics[damper][excitation] (claim inputs) for a variant: the variant's rows where it has
    any, the base rows elsewhere."""
    out: dict[str, dict[str, dict[str, float]]] = {}
    for d in ALL_DAMPERS:
        out[d] = {}
        for e in EXCITATIONS:
            rows = measures.get((wiring, d, variant, e)) or measures[(wiring, d, "base", e)]
            out[d][e] = aggregate([_primary(r, e, raw, settle_key) for r in rows], per_seed)
    return out


def _variant_metrics(measures: Mapping, wiring: str, name: str) -> dict:
    if name == "measure_raw_rms":
        return _metrics_for(measures, wiring, "base", raw=True)
    if name == "stationarity_per_seed":
        return _metrics_for(measures, wiring, "base", per_seed=True)
    if name == "settle_band_1pct":
        return _metrics_for(measures, wiring, "base", settle_key="settling_time_1pct")
    if name == "settle_band_5pct":
        return _metrics_for(measures, wiring, "base", settle_key="settling_time_5pct")
    return _metrics_for(measures, wiring, name)


# --------------------------------------------------------------------------- outputs
def _finite(x: Any) -> Any:
    """JSON-safe copy: non-finite floats become None."""
    if isinstance(x, dict):
        return {str(k): _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


def _fmt_check(ch: Mapping[str, Any]) -> str:
    v = ch["value"]
    if ch["unit"] == "s":
        s = "not settled" if not math.isfinite(v) else f"{v:.2f} s"
    elif ch["unit"] == "mm":
        s = f"{v:.2f} mm"
    else:
        s = f"{v:.2f}"
    return s


def _numbers_cell(claim: Mapping[str, Any], metrics: Mapping) -> str:
    """Compact summary of the numbers behind a claim for the table."""
    cid = claim["id"]
    mm = lambda d, e: f"{1e3 * metrics[d][e]['rms']:.1f}"  # noqa: E731
    if cid == "C1":
        ratios = [c["value"] for c in claim["checks"]]
        fails = [f"{c['check']} {c['value']:.2f}" for c in claim["checks"] if not c["passed"]]
        s = f"RMS/passive {min(ratios):.2f}-{max(ratios):.2f}; {claim['passed']}/{claim['n_checks']} beat passive"
        if fails:
            s += "; fails: " + ", ".join(fails)
        return s
    if cid == "C2":
        return (f"RMS mm: B {mm('bingham', 'noise')}, BW {mm('bouc_wen', 'noise')} vs D {mm('dahl', 'noise')}, "
                f"L {mm('lugre', 'noise')} (passive {mm('passive', 'noise')}); ratios "
                + ", ".join(f"{c['check']} {c['value']:.2f}" for c in claim["checks"]))
    if cid == "C3":
        return "settling: " + ", ".join(f"{c['check']} {_fmt_check(c)}" for c in claim["checks"])
    if cid == "C4":
        e = "sine_2.1"
        return (f"RMS mm: P {mm('passive', e)}, B {mm('bingham', e)}, D {mm('dahl', e)}, L {mm('lugre', e)}, "
                f"BW {mm('bouc_wen', e)}")
    if cid == "C5":
        e = "sine_20.8"
        pk = ", ".join(f"{LABELS[d][0] if d != 'bouc_wen' else 'BW'} {1e3 * metrics[d][e]['peak']:.1f}" for d in MODELS)
        return (f"RMS mm: P {1e3 * metrics['passive'][e]['rms']:.2f}, "
                + ", ".join(f"{'BW' if d == 'bouc_wen' else LABELS[d][0]} {1e3 * metrics[d][e]['rms']:.2f}"
                            for d in MODELS) + f"; peak after 2 s mm: {pk}")
    if cid == "C6":
        e = "sine_noise"
        ratio = lambda d: math.sqrt(metrics[d][e]["ms_last"] / metrics[d][e]["ms_prev"])  # noqa: E731
        return ("RMS last 2 s / previous 2 s (seed ensemble): " + ", ".join(
            f"{'BW' if d == 'bouc_wen' else LABELS[d]} {ratio(d):.2f}" for d in ALL_DAMPERS)
            + f"; stable if within 1/{1 + THRESHOLDS['stable']:g}..{1 + THRESHOLDS['stable']:g}")
    return ""


def claims_table(claims_by_wiring: Mapping[str, list[dict[str, Any]]],
                 metrics_by_wiring: Mapping[str, Mapping]) -> str:
    """The markdown claims table, one row per claim, numbers and verdict per wiring."""
    wirings = list(claims_by_wiring)
    head = "| claim | paper | " + " | ".join(f"{w}: numbers | {w}: verdict" for w in wirings) + " |"
    sep = "|---|---|" + "---|---|" * len(wirings)
    lines = [head, sep]
    for i, c in enumerate(CLAIMS):
        cells = [c.id, c.paper]
        for w in wirings:
            cl = claims_by_wiring[w][i]
            cells += [_numbers_cell(cl, metrics_by_wiring[w]), f"**{cl['verdict']}** ({cl['passed']}/{cl['n_checks']})"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def metrics_table(metrics: Mapping, wiring: str) -> str:
    lines = [f"RMS body displacement [mm] ({wiring} wiring; step: about z_final from t0; noise roads: mean over seeds)",
             "", "| damper | " + " | ".join(EXCITATIONS) + " | step settling [s] | step z_final [mm] |",
             "|---|" + "---|" * (len(EXCITATIONS) + 2)]
    for d in ALL_DAMPERS:
        ts = metrics[d]["step"]["settling_time"]
        cells = [f"{1e3 * metrics[d][e]['rms']:.2f}" for e in EXCITATIONS]
        cells.append("not settled" if not math.isfinite(ts) else f"{ts:.2f}")
        cells.append(f"{1e3 * metrics[d]['step'].get('z_final', math.nan):.1f}")
        lines.append(f"| {LABELS[d]} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _definitions_md() -> str:
    th = THRESHOLDS
    lines = ["## Definitions and rules", ""]
    lines += [f"- **{k}**: {v}" for k, v in DEFINITIONS.items()]
    lines += [
        f"- **much more damping**: RMS at least {th['much']:.0%} lower (a <= {1 - th['much']:.2f} b).",
        f"- **tie**: RMS within {th['tie']:.0%} of each other counts as neither better nor poorer.",
        f"- **slightly better / poorer**: RMS lower / higher by more than a tie and at most {th['slight']:.0%} "
        f"({1 - th['slight']:.2f} b <= a < {1 - th['tie']:.2f} b; {1 + th['tie']:.2f} b < a <= {1 + th['slight']:.2f} b).",
        f"- **about T s**: within +-{th['about']:.0%} of T. **in less than 2 s**: settling time < {th['fast']:g} s.",
        f"- **within +-5 mm after about 2 s**: max |z_s| over t >= {th['skip']:g} s <= {1e3 * th['band_20_8']:g} mm.",
        f"- **stable steady state**: stationarity index <= ln(1 + {th['stable']:g}) = {math.log1p(th['stable']):.3f} "
        f"(RMS of the last {th['window']:g} s within a factor {1 + th['stable']:g} of the previous {th['window']:g} s).",
        f"- **outperform / beat**: RMS lower by more than a tie (a < {1 - th['tie']:.2f} b).",
        f"- **verdict**: `holds` if every check of the claim passes, `partly` if at least {th['partly']:.0%} pass, "
        "`does not hold` otherwise. Verdicts are computed by `agents.reproduce.verdict` from the checks below.",
    ]
    return "\n".join(lines)


def write_claims_md(path: Path, report: Mapping[str, Any]) -> None:
    s = report["settings"]
    wirings = s["wirings"]
    claims = {w: report["claims"][w] for w in wirings}
    metrics = report["_metrics"]
    out = ["# Eshkabilov (MR dampers, quarter car): claims checked by simulation", "",
           f"Generated by `qcar reproduce` in {report['runtime_s']:.1f} s. Duration {s['duration']:g} s, "
           f"sim_dt {1e3 * SIM_DT:g} ms, constant {VOLTAGE:g} V, Tables 1-5 (core defaults), "
           f"noise roads: {s['n_seeds']} seeds {SEED_BASE}...{SEED_BASE + s['n_seeds'] - 1}. "
           "Wirings: " + "; ".join(WIRING_LABELS[w] for w in wirings) + ".", "",
           "## Claims", "", claims_table(claims, metrics), "", _definitions_md(), ""]
    for w in wirings:
        out += [f"## Measures, {w} wiring", "", metrics_table(metrics[w], w), ""]
    for w in wirings:
        out += [f"## Checks, {w} wiring", ""]
        for cl in claims[w]:
            out.append(f"- **{cl['id']}** ({cl['verdict']}, {cl['passed']}/{cl['n_checks']}): {cl['rule']}")
            out.append("  " + "; ".join(f"{ch['check']} = {_fmt_check(ch)} [{ch['rule']}] "
                                       f"{'pass' if ch['passed'] else 'FAIL'}" for ch in cl["checks"]))
        out.append("")
    if report.get("sensitivity"):
        out += ["## Sensitivity of the verdicts to the paper's unspecified choices", "",
                "| variant | " + " | ".join(f"{w}: C1-C6" for w in wirings) + " | changed |",
                "|---|" + "---|" * (len(wirings) + 1)]
        short = {"holds": "H", "partly": "P", "does not hold": "N"}
        base = " | ".join(" ".join(short[c["verdict"]] for c in claims[w]) for w in wirings)
        out.append(f"| base | {base} | |")
        for name, v in report["sensitivity"].items():
            cells = " | ".join(" ".join(short[x] for x in v["verdicts"][w]) for w in wirings)
            ch = ", ".join(v["changed"]) or "none"
            out.append(f"| {name}: {SENSITIVITY[name]['text']} | {cells} | {ch} |")
        out += ["", "H = holds, P = partly, N = does not hold (claims C1..C6 in order).", ""]
    modes = report["linear_modes"]
    out += ["## Small-amplitude modes (linearised kernel right-hand side at rest, 5 V)", "",
            "| damper | " + " | ".join(f"{w}: modes [Hz] (damping ratio)" for w in wirings) + " |",
            "|---|" + "---|" * len(wirings)]
    for d in ALL_DAMPERS:
        cells = [", ".join(f"{m['f_n_hz']:.2f} ({m['zeta']:.2f})" for m in modes[w][d]) or "overdamped"
                 for w in wirings]
        out.append(f"| {LABELS[d]} | " + " | ".join(cells) + " |")
    pn = report["physics"]
    out += ["", "## Physics notes", "",
            f"- Bouc-Wen at 5 V: alpha = {pn['bw_alpha_5V']:.0f} N/m, C0 = {pn['bw_c0_5V']:.0f} N s/m; y saturates "
            f"only at {pn['bw_y_saturation']:.2f}, so for road-size strokes y = A z and the element is a "
            f"{pn['bw_small_stroke_stiffness'] / 1e3:.0f} kN/m spring ({pn['bw_stiffness_over_ks']:.1f} k_s) in parallel "
            "with k_s: the suspension nearly locks and body + wheel bounce together on the tyre. Rigid-lock limit "
            f"sqrt(k_u/(m_s+m_u))/2pi = {pn['locked_mode_hz']:.2f} Hz; with the finite suspension stiffness the "
            "linearised mode is " + ", ".join(f"{modes[w]['bouc_wen'][0]['f_n_hz']:.2f} Hz ({w})" for w in wirings)
            + f" instead of the passive {pn['passive_body_hz']:.2f} Hz body mode, so the paper's 2.1 Hz sine now "
            "excites a resonance instead of being isolated.",
            f"- Sprung wiring: the damper force depends on the absolute body motion, a skyhook-like element; for "
            f"Bouc-Wen a {pn['bw_small_stroke_stiffness'] / 1e3:.0f} kN/m spring to the sky that holds the body near "
            f"its initial height (step: body settles at k_s h/(k_s + k_bw) = {1e3 * pn['sprung_bw_step_level']:.1f} mm "
            "instead of 75 mm).",
            f"- Dahl at 5 V: friction-like force up to {pn['dahl_friction_5V']:.0f} N reached over about "
            f"{1e3 * pn['dahl_stroke']:.0f} mm of stroke (initial stiffness {pn['dahl_small_stroke_stiffness'] / 1e3:.0f} kN/m).",
            f"- LuGre: bristle damping sigma_1 = {pn['lugre_sigma1']:.0f} N s/m acts fully for strokes below "
            f"y_ss ~ {1e3 * pn['lugre_y_ss_range']:.0f}-50 mm (critical damping of the body on k_s: "
            f"{pn['critical_damping_body']:.0f} N s/m), although its sliding force is only 10-25 N.",
            f"- Peak |F_mr| over the hysteresis stroke ({1e3 * HYST_AMPLITUDE:g} mm, {HYST_FREQUENCY:g} Hz) at "
            + ", ".join(HYST_VOLTAGES_TXT) + ": " + "; ".join(
                f"{LABELS[d]} " + "/".join(f"{v / 1e3:.2f}" for v in report["hysteresis_peaks"][d].values()) + " kN"
                for d in MODELS) + " (body weight 24.5 kN).",
            f"- Bingham: F_c = {pn['bingham_fc_5V']:.0f} N; its tanh-smoothed sgn adds "
            f"{pn['bingham_small_velocity_damping']:.0f} N s/m below |v| ~ v_eps = 10 mm/s.",
            ""]
    for w in wirings:
        m = metrics[w]
        for d in ("lugre", "bouc_wen"):
            slow = min(modes[w][d], key=lambda x: x["zeta"] * x["f_n_hz"]) if modes[w][d] else None
            if slow is None:
                continue
            tau = 1.0 / (slow["zeta"] * 2 * math.pi * slow["f_n_hz"])
            a0 = m[d]["step"]["peak"]
            band = THRESHOLDS["settle_band"] * 0.075
            est = tau * math.log(a0 / band) if a0 > band else 0.0
            out.append(f"- {w} wiring, {LABELS[d]} step: slowest small-amplitude mode {slow['f_n_hz']:.2f} Hz, "
                       f"damping ratio {slow['zeta']:.2f}, decay time constant {tau:.2f} s; from its "
                       f"{1e3 * a0:.1f} mm overshoot to the 1.5 mm band takes about {est:.1f} s "
                       f"(measured {m[d]['step']['settling_time']:.2f} s).")
    if report.get("frequency_sweep"):
        sw = report["frequency_sweep"]
        for w in wirings:
            out.append(f"- {w} wiring, 75 mm sine sweep {sw['freqs_hz'][0]:g}-{sw['freqs_hz'][-1]:g} Hz: body "
                       "amplitude ratio peaks at " + ", ".join(
                           f"{LABELS[d]} {sw['peak_hz'][w][d]:g} Hz" for d in ALL_DAMPERS)
                       + "; ratio at 2.1 Hz: " + ", ".join(
                           f"{LABELS[d]} {sw['ratio_at_2.1'][w][d]:.2f}" for d in ALL_DAMPERS) + ".")
    out.append("")
    out += ["## Figures", ""]
    for f in report.get("figures", []):
        out.append(f"- `{f}`")
    path.write_text("\n".join(out) + "\n")


# --------------------------------------------------------------------------- figures
def _figure(w: float, h: float):
    from matplotlib.figure import Figure

    return Figure(figsize=(w, h), dpi=110, layout="constrained")


def time_figure(path: Path, traces: Mapping, wiring: str, excitation: str, duration: float) -> None:
    """Body displacement vs time: passive against each model (figures 10-19 of the paper)."""
    fig = _figure(11, 7)
    axes = fig.subplots(2, 2, sharex=True, sharey=True)
    t, zp, road = traces[(wiring, "passive", excitation)]
    info = EXCITATIONS[excitation]
    for ax, d in zip(axes.flat, MODELS):
        _, zd, _ = traces[(wiring, d, excitation)]
        if excitation == "step":
            ax.plot(t, 1e3 * road, color="k", lw=0.8, ls=":", label="road")
        ax.plot(t, 1e3 * zp, color=COLORS["passive"], lw=0.8, label="passive")
        ax.plot(t, 1e3 * zd, color=COLORS[d], lw=0.8, label=f"{LABELS[d]} (5 V)")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
        ax.set_title(LABELS[d], fontsize=10)
    for ax in axes[1]:
        ax.set_xlabel("time [s]")
    for ax in axes[:, 0]:
        ax.set_ylabel("body displacement z_s [mm]")
    axes[0, 0].set_xlim(0, duration)
    fig.suptitle(f"{info['label']} (cf. paper fig. {info['figure']})\n{WIRING_LABELS[wiring]}, 5 V, "
                 f"Tables 1-5" + (f", noise seed {SEED_BASE}" if info["random"] else ""), fontsize=11)
    fig.savefig(path)


def hysteresis_figure(path: Path, damper: str) -> None:
    """Force vs displacement and force vs velocity under a prescribed sine stroke (cf. fig. 3)."""
    x, v, forces = hysteresis_loops(damper)
    fig = _figure(11, 4.6)
    ax_x, ax_v = fig.subplots(1, 2)
    for (u, f), ls in zip(forces.items(), ("-", "--", "-.", ":")):
        ax_x.plot(1e3 * x, 1e-3 * f, ls=ls, lw=1.3, label=f"{u:g} V")
        ax_v.plot(v, 1e-3 * f, ls=ls, lw=1.3, label=f"{u:g} V")
    ax_x.set_xlabel("relative displacement z [mm]")
    ax_v.set_xlabel("relative velocity dz/dt [m/s]")
    for ax in (ax_x, ax_v):
        ax.set_ylabel("damper force F_mr [kN]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"{LABELS[damper]} model: hysteresis under z = {1e3 * HYST_AMPLITUDE:g} mm "
                 f"sin(2 pi {HYST_FREQUENCY:g} Hz t), last of 3 cycles (cf. paper fig. 3)", fontsize=11)
    fig.savefig(path)


def summary_figure(path: Path, metrics_by_wiring: Mapping) -> None:
    """RMS body displacement of each model relative to passive, per excitation and wiring."""
    wirings = list(metrics_by_wiring)
    fig = _figure(11, 3.8 * len(wirings))
    axes = np.atleast_1d(fig.subplots(len(wirings), 1, sharex=True))
    exc = list(EXCITATIONS)
    xs = np.arange(len(exc))
    bw = 0.2
    for ax, w in zip(axes, wirings):
        m = metrics_by_wiring[w]
        for j, d in enumerate(MODELS):
            r = [m[d][e]["rms"] / m["passive"][e]["rms"] for e in exc]
            ax.bar(xs + (j - 1.5) * bw, r, bw, color=COLORS[d], label=LABELS[d])
        ax.axhline(1.0, color="k", lw=1, ls="--", label="passive = 1")
        ax.set_yscale("log")
        ax.set_ylabel("RMS z_s / RMS z_s passive [-]")
        ax.set_title(WIRING_LABELS[w], fontsize=10)
        ax.grid(True, axis="y", alpha=0.3, which="both")
        ax.legend(fontsize=8, ncol=5, loc="upper left")
    axes[-1].set_xticks(xs, [EXCITATIONS[e]["label"].split(" (")[0].replace(" + ", "\n+ ") for e in exc], fontsize=8)
    fig.suptitle("Body displacement RMS relative to the passive suspension (below 1: the MR model is better)",
                 fontsize=11)
    fig.savefig(path)


def sweep_figure(path: Path, sweep: Mapping[str, Any]) -> None:
    """Body amplitude ratio vs road-sine frequency (explains C4: Bouc-Wen's resonance near 2.1 Hz)."""
    wirings = list(sweep["ratio"])
    fig = _figure(11, 4.6)
    axes = np.atleast_1d(fig.subplots(1, len(wirings), sharey=True))
    f = np.asarray(sweep["freqs_hz"])
    for ax, w in zip(axes, wirings):
        for d in ALL_DAMPERS:
            ax.plot(f, sweep["ratio"][w][d], marker="o", ms=3, lw=1.2, color=COLORS[d], label=LABELS[d])
        ax.axvline(2.1, color="k", ls="--", lw=1, label="2.1 Hz (paper)")
        ax.set_xlabel("road sine frequency [Hz] (amplitude 75 mm)")
        ax.set_title(WIRING_LABELS[w], fontsize=10)
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("body amplitude / road amplitude [-]")
    axes[0].legend(fontsize=8)
    fig.suptitle(f"Steady-state body response to 75 mm road sines at 5 V (last {sweep['tail']:g} s of "
                 f"{sweep['duration']:g} s)", fontsize=11)
    fig.savefig(path)


# --------------------------------------------------------------------------- driver
def _wirings(w: str) -> tuple[str, ...]:
    if w == "both":
        return ("relative", "sprung")
    if w not in ("relative", "sprung"):
        raise ValueError(f"unknown wiring {w!r}; valid: ['relative', 'sprung', 'both']")
    return (w,)


def reproduce(out: str | Path = "results/reproduce", wiring: str | Sequence[str] = "both",
              duration: float = DEFAULT_DURATION, n_seeds: int = DEFAULT_SEEDS, sensitivity: bool = True,
              figures: bool = True, progress: bool = True) -> dict[str, Any]:
    """Run the reproduction, write ``claims.md``, ``claims.json`` and figures into ``out`` and
    return the report (the contents of ``claims.json``)."""
    from qcar_env.roads.spec import resolve

    t_start = time.perf_counter()
    wirings = _wirings(wiring) if isinstance(wiring, str) else tuple(wiring)
    for w in wirings:
        _wirings(w)
    duration = float(duration)
    if not (math.isfinite(duration) and duration >= 3.0):
        raise ValueError(f"duration must be >= 3 s (the step is at 1 s, measures need 2 s windows), got {duration!r}")
    if int(n_seeds) < 1:
        raise ValueError(f"seeds must be >= 1, got {n_seeds!r}")
    n_seeds = int(n_seeds)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)

    n_fig = (len(EXCITATIONS) * len(wirings) + len(MODELS) + 1 + int(sensitivity)) if figures else 0
    n_tasks = len(plan(wirings, n_seeds, sensitivity)) + (len(sweep_tasks(wirings)) if sensitivity else 0)
    bar = _progress(n_tasks + n_fig, progress, "qcar reproduce")
    measures, traces = simulate_all(wirings, duration, n_seeds, sensitivity, progress, bar=bar)
    sweep = frequency_sweep(wirings, bar) if sensitivity else None

    metrics = {w: _metrics_for(measures, w) for w in wirings}
    claims = {w: evaluate_claims(metrics[w]) for w in wirings}
    sens: dict[str, Any] = {}
    if sensitivity:
        for name in SENSITIVITY:
            verdicts, changed = {}, []
            for w in wirings:
                vc = evaluate_claims(_variant_metrics(measures, w, name))
                verdicts[w] = [c["verdict"] for c in vc]
                for c0, c1 in zip(claims[w], vc):
                    if c0["verdict"] != c1["verdict"]:
                        changed.append(f"{w} {c0['id']} {c0['verdict']} -> {c1['verdict']}")
            sens[name] = {"text": SENSITIVITY[name]["text"], "verdicts": verdicts, "changed": changed}

    fig_files: list[str] = []
    if figures:
        for w in wirings:
            for e in EXCITATIONS:
                name = f"time_{e}_{w}.png"
                bar.set_postfix_str(name, refresh=False)
                time_figure(out / name, traces, w, e, duration)
                fig_files.append(name)
                bar.update(1)
        for d in MODELS:
            name = f"hysteresis_{d}.png"
            hysteresis_figure(out / name, d)
            fig_files.append(name)
            bar.update(1)
        summary_figure(out / "summary.png", metrics)
        fig_files.append("summary.png")
        bar.update(1)
        if sweep is not None:
            sweep_figure(out / "frequency_response.png", sweep)
            fig_files.append("frequency_response.png")
            bar.update(1)
    bar.close()

    per_row: dict[str, Any] = {}
    for (w, d, v, e), rows in measures.items():
        entry = {"mean": aggregate(rows)}
        if v == "base":
            entry["per_seed"] = rows
        per_row.setdefault(w, {}).setdefault(d, {}).setdefault(v, {})[e] = entry
    report: dict[str, Any] = {
        "paper": "Eshkabilov, Modeling and simulation of non-linear and hysteresis behavior of "
                 "magneto-rheological dampers in the example of quarter-car model",
        "settings": {"wirings": list(wirings), "duration": duration, "n_seeds": n_seeds,
                     "seeds": [SEED_BASE + i for i in range(n_seeds)], "voltage": VOLTAGE, "sim_dt": SIM_DT,
                     "control_dt": CONTROL_DT, "sensitivity": bool(sensitivity),
                     "excitations": {e: {"road": resolve(_road(e, SEED_BASE if v["random"] else None)),
                                         "label": v["label"]} for e, v in EXCITATIONS.items()}},
        "thresholds": dict(THRESHOLDS),
        "definitions": dict(DEFINITIONS),
        "claims": claims,
        "metrics": metrics,
        "measures": per_row,
        "sensitivity": sens,
        "linear_modes": {w: {d: linear_modes(d, w) for d in ALL_DAMPERS} for w in wirings},
        "physics": physics_notes(),
        "hysteresis_peaks": hysteresis_peaks(),
        "frequency_sweep": sweep,
        "figures": fig_files,
    }
    report["runtime_s"] = time.perf_counter() - t_start
    report["_metrics"] = metrics
    write_claims_md(out / "claims.md", report)
    del report["_metrics"]
    with open(out / "claims.json", "w") as fh:
        json.dump(_finite(report), fh, indent=1)
    return report


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", default="results/reproduce", help="output folder (default: results/reproduce)")
    parser.add_argument("--wiring", default="both", choices=["relative", "sprung", "both"],
                        help="damper input: relative (physical, z_s - z_u), sprung (the paper's Simulink wiring, "
                             "z_s) or both (default)")
    parser.add_argument("--duration", type=float, default=DEFAULT_DURATION,
                        help=f"simulated seconds per run (default {DEFAULT_DURATION:g}; >= 15 to see Dahl's 13 s "
                             "settling claim)")
    parser.add_argument("--seeds", type=int, default=DEFAULT_SEEDS,
                        help=f"noise realisations per random road (default {DEFAULT_SEEDS}, seeds from {SEED_BASE})")
    parser.add_argument("--no-sensitivity", dest="sensitivity", action="store_false",
                        help="skip the sensitivity study of the unspecified choices")
    parser.add_argument("--no-figures", dest="figures", action="store_false", help="write no PNG figures")
    parser.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    report = reproduce(args.out, args.wiring, args.duration, args.seeds, args.sensitivity, args.figures,
                       args.progress)
    out = Path(args.out)
    print(f"qcar reproduce: {report['runtime_s']:.1f} s, wrote {out / 'claims.md'}, {out / 'claims.json'} "
          f"and {len(report['figures'])} figures")
    for w, cl in report["claims"].items():
        print(f"  {w:8s} " + "  ".join(f"{c['id']}: {c['verdict']}" for c in cl))
    return 0
