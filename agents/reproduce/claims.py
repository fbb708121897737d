"""The paper's six claims (C1-C6) as numeric checks: the thresholds, the comparison rules
("better", "much better", "about", ...), each claim's checks and the verdict rule. Nothing here
simulates: :func:`evaluate_claims` takes the aggregated measures."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

from .paper import EXCITATIONS, MODELS

__all__ = ["THRESHOLDS", "Claim", "CLAIMS", "verdict", "is_better", "much_better", "slightly_better",
           "slightly_poorer", "about", "under", "within_band", "is_stable", "evaluate_claims"]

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
    """A claim of the paper: its text, the rule in words and the function giving its checks."""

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
    (keys ``rms``, ``peak``, ``settling_time``, ``stationarity``; SI units, see :func:`agents.reproduce.measures.aggregate`)."""
    th = dict(THRESHOLDS)
    th.update(thresholds or {})
    out = []
    for c in CLAIMS:
        checks = c.checks(metrics, th)
        out.append({"id": c.id, "paper": c.paper, "rule": c.rule, "checks": checks,
                    "passed": sum(ch["passed"] for ch in checks), "n_checks": len(checks),
                    "verdict": verdict([ch["passed"] for ch in checks], th["partly"])})
    return out

