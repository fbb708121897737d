"""The measures of the reproduction: what each body-displacement record reduces to (RMS, peak,
settling time, stationarity, ...; :data:`DEFINITIONS`), their seed aggregates and the claim
inputs ``metrics[damper][excitation]`` of the base run and of each sensitivity variant."""

from __future__ import annotations

import math
from typing import Mapping, Sequence

import numpy as np

from .claims import THRESHOLDS
from .paper import ALL_DAMPERS, EXCITATIONS

__all__ = ["DEFINITIONS", "stationarity", "row_measures", "aggregate", "metrics_for", "variant_metrics"]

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


# --------------------------------------------------------------------------- measures
def stationarity(ms_last: float, ms_prev: float) -> float:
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
        "stationarity_seed": stationarity(ms_last, ms_prev),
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
        out["stationarity"] = out["stationarity_seed"] if per_seed_stationarity else stationarity(
            out["ms_last"], out["ms_prev"])
    return out


def metrics_for(measures: Mapping, wiring: str, variant: str = "base", raw: bool = False,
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


def variant_metrics(measures: Mapping, wiring: str, name: str) -> dict[str, dict[str, dict[str, float]]]:
    """The claim inputs of a sensitivity variant (:data:`agents.reproduce.paper.SENSITIVITY`): a
    measure variant re-reduces the base records, the others use their own rows."""
    if name == "measure_raw_rms":
        return metrics_for(measures, wiring, "base", raw=True)
    if name == "stationarity_per_seed":
        return metrics_for(measures, wiring, "base", per_seed=True)
    if name == "settle_band_1pct":
        return metrics_for(measures, wiring, "base", settle_key="settling_time_1pct")
    if name == "settle_band_5pct":
        return metrics_for(measures, wiring, "base", settle_key="settling_time_5pct")
    return metrics_for(measures, wiring, name)

