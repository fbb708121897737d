"""Tests for agents.reproduce (``qcar reproduce``): verdict rules, claims computed from
simulations, figures and the CLI entry point. Short durations keep the whole file well under 60 s."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import pytest

from agents import reproduce as R
from agents.reproduce.measures import stationarity

VERDICTS = {"holds", "partly", "does not hold"}


# --------------------------------------------------------------------------- rule functions
def test_verdict_rule() -> None:
    assert R.verdict([True, True, True]) == "holds"
    assert R.verdict([True, False]) == "partly"          # half passes
    assert R.verdict([True, True, False]) == "partly"
    assert R.verdict([True, False, False]) == "does not hold"
    assert R.verdict([False]) == "does not hold"
    assert R.verdict([True, False, False, False], partly=0.25) == "partly"
    with pytest.raises(ValueError):
        R.verdict([])


def test_comparison_rules_both_outcomes() -> None:
    assert R.is_better(1.0, 2.0) and not R.is_better(2.0, 1.0) and not R.is_better(1.0, 1.0)
    assert not R.is_better(math.inf, 1.0)
    assert R.much_better(0.70, 1.0) and R.much_better(0.75, 1.0) and not R.much_better(0.80, 1.0)
    assert R.slightly_better(0.9, 1.0) and not R.slightly_better(0.5, 1.0) and not R.slightly_better(1.0, 1.0)
    assert R.slightly_poorer(1.1, 1.0) and not R.slightly_poorer(1.5, 1.0) and not R.slightly_poorer(0.9, 1.0)
    assert R.about(8.5, 8.0) and R.about(6.0, 8.0) and not R.about(5.9, 8.0) and not R.about(math.inf, 8.0)
    assert R.under(1.5, 2.0) and not R.under(2.0, 2.0) and not R.under(math.inf, 2.0)
    assert R.within_band(0.004, 0.005) and not R.within_band(0.006, 0.005)
    assert R.is_stable(math.log(1.2)) and not R.is_stable(math.log(1.3)) and not R.is_stable(math.inf)
    # thresholds are parameters, not constants baked into the rule
    assert R.much_better(0.85, 1.0, much=0.1) and not R.much_better(0.85, 1.0)


def _metrics(rms: dict, settle: dict | None = None, peak: dict | None = None, stat: dict | None = None) -> dict:
    """Synthetic metrics[damper][excitation]; rms values per (damper, excitation) in metres."""
    out = {}
    for d in R.ALL_DAMPERS:
        out[d] = {}
        for e in R.EXCITATIONS:
            out[d][e] = {"rms": rms[d][e], "peak": (peak or {}).get(d, 0.002),
                         "settling_time": (settle or {}).get(d, math.inf) if e == "step" else math.nan,
                         "stationarity": (stat or {}).get(d, 0.0), "ms_last": 1.0, "ms_prev": 1.0}
    return out


def _claims_hold() -> dict:
    e_all = list(R.EXCITATIONS)
    rms = {"passive": {e: 0.010 for e in e_all}}
    rms["bingham"] = {e: 0.006 for e in e_all}
    rms["dahl"] = {e: 0.009 for e in e_all}
    rms["lugre"] = {e: 0.009 for e in e_all}
    rms["bouc_wen"] = {e: 0.005 for e in e_all}
    for d, v in (("bingham", 0.0090), ("dahl", 0.0095), ("lugre", 0.0085), ("bouc_wen", 0.004)):
        rms[d]["sine_2.1"] = v
    for d, v in (("bingham", 0.005), ("dahl", 0.005), ("lugre", 0.005), ("bouc_wen", 0.0055)):
        rms[d]["sine_20.8"] = v
    return _metrics(rms, settle={"lugre": 1.5, "bouc_wen": 1.8, "bingham": 8.3, "dahl": 12.5},
                    stat={"bingham": 0.5, "dahl": 0.6, "lugre": 0.05, "bouc_wen": 0.05})


def test_claims_all_hold_on_synthetic_numbers() -> None:
    claims = R.evaluate_claims(_claims_hold())
    assert [c["id"] for c in claims] == ["C1", "C2", "C3", "C4", "C5", "C6"]
    assert all(c["verdict"] == "holds" for c in claims), [(c["id"], c["verdict"]) for c in claims]


def test_claims_fail_on_synthetic_numbers() -> None:
    m = _claims_hold()
    for e in R.EXCITATIONS:                      # every model worse than passive everywhere
        for d in R.MODELS:
            m[d][e]["rms"] = 2.0 * m["passive"][e]["rms"]
    for d in ("bingham", "bouc_wen"):            # Bingham/Bouc-Wen worst on noise
        m[d]["noise"]["rms"] = 5.0 * m["passive"]["noise"]["rms"]
    m["bouc_wen"]["sine_2.1"]["rms"] = 9.0 * m["passive"]["sine_2.1"]["rms"]
    m["bouc_wen"]["sine_20.8"]["rms"] = 0.1 * m["passive"]["sine_20.8"]["rms"]
    for d in R.MODELS:
        m[d]["step"]["settling_time"] = math.inf
        m[d]["sine_20.8"]["peak"] = 0.02
        m[d]["sine_noise"]["stationarity"] = 0.0
    claims = {c["id"]: c for c in R.evaluate_claims(m)}
    assert all(c["verdict"] == "does not hold" for c in claims.values()), \
        [(k, c["verdict"]) for k, c in claims.items()]
    # a partial case: C3 with the slow models right and the fast ones wrong
    m2 = _claims_hold()
    m2["lugre"]["step"]["settling_time"] = 3.4
    m2["bouc_wen"]["step"]["settling_time"] = 3.6
    c3 = R.evaluate_claims(m2)[2]
    assert c3["id"] == "C3" and c3["verdict"] == "partly" and c3["passed"] == 2


def test_thresholds_drive_the_verdict() -> None:
    m = _claims_hold()
    assert R.evaluate_claims(m)[1]["verdict"] == "holds"
    # Bingham/Dahl = 0.67: 'much better' at 25 %, not at 50 %
    assert R.evaluate_claims(m, {"much": 0.5})[1]["verdict"] != "holds"


def test_stationarity_index() -> None:
    assert stationarity(1.0, 1.0) == 0.0
    assert stationarity(4.0, 1.0) == pytest.approx(math.log(2.0))
    assert stationarity(1.0, 4.0) == pytest.approx(math.log(2.0))
    assert stationarity(0.0, 1.0) == math.inf


def test_linear_modes_bouc_wen_stiffens() -> None:
    passive = R.linear_modes("passive", "relative")
    assert [round(m["f_n_hz"], 2) for m in passive] == [0.84, 6.78]
    bw = R.linear_modes("bouc_wen", "relative")
    assert 1.4 < bw[0]["f_n_hz"] < 1.7          # 389 kN/m element in parallel with k_s
    notes = R.physics_notes()
    assert notes["bw_small_stroke_stiffness"] == pytest.approx(258952 * 1.5 + 300)
    assert notes["locked_mode_hz"] == pytest.approx(2.12, abs=0.01)


# --------------------------------------------------------------------------- simulations
@pytest.fixture(scope="module")
def short_run(tmp_path_factory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("reproduce")
    report = R.reproduce(out, wiring="relative", duration=4.0, n_seeds=2, sensitivity=False, figures=True,
                         progress=False)
    return out, report


def test_short_run_has_all_claims_from_simulation(short_run) -> None:
    out, report = short_run
    claims = report["claims"]["relative"]
    assert [c["id"] for c in claims] == ["C1", "C2", "C3", "C4", "C5", "C6"]
    for c in claims:
        assert c["verdict"] in VERDICTS
        assert c["n_checks"] == len(c["checks"]) >= 2
        for ch in c["checks"]:
            assert isinstance(ch["value"], float) and isinstance(ch["passed"], bool)
    # the verdicts are recomputed from the simulated measures, not stored text
    again = R.evaluate_claims(report["metrics"]["relative"])
    assert [c["verdict"] for c in again] == [c["verdict"] for c in claims]
    # the measures are those of the simulation: passive body RMS on the 2.1 Hz sine is tens of mm
    m = report["metrics"]["relative"]
    assert 1e-3 < m["passive"]["sine_2.1"]["rms"] < 0.2
    assert m["bouc_wen"]["sine_2.1"]["rms"] > m["passive"]["sine_2.1"]["rms"]
    # claims.md: one table row per claim with a verdict per wiring; claims.json holds the numbers
    md = (out / "claims.md").read_text()
    rows = [ln for ln in md.splitlines() if ln.startswith("| C")]
    assert [r.split("|")[1].strip() for r in rows] == ["C1", "C2", "C3", "C4", "C5", "C6"]
    for r in rows:
        assert any(f"**{v}**" in r for v in VERDICTS)
    data = json.loads((out / "claims.json").read_text())
    assert [c["verdict"] for c in data["claims"]["relative"]] == [c["verdict"] for c in claims]
    assert data["settings"]["duration"] == 4.0 and data["thresholds"]["much"] == R.THRESHOLDS["much"]


def test_short_run_verdicts_follow_the_numbers(short_run) -> None:
    _, report = short_run
    m = copy.deepcopy(report["metrics"]["relative"])
    for e in R.EXCITATIONS:
        for d in R.MODELS:
            m[d][e]["rms"] = 10.0 * m["passive"][e]["rms"]
    assert R.evaluate_claims(m)[0]["verdict"] == "does not hold"


def test_figures_written(short_run) -> None:
    import matplotlib.image as mpimg

    out, report = short_run
    names = report["figures"]
    assert {f"time_{e}_relative.png" for e in R.EXCITATIONS} <= set(names)
    assert {f"hysteresis_{d}.png" for d in R.MODELS} <= set(names)
    for name in names:
        p = out / name
        assert p.stat().st_size > 20_000, name
        img = mpimg.imread(p)
        assert img.ndim == 3 and img.shape[0] > 300 and img.shape[1] > 600
        assert img.std() > 0.01


def test_cli_reproduce(tmp_path) -> None:
    from agents.cli import main

    out = tmp_path / "tmp"
    rc = main(["reproduce", "--out", str(out), "--wiring", "sprung", "--duration", "4", "--seeds", "1",
               "--no-progress", "--no-figures"])
    assert rc == 0
    data = json.loads((out / "claims.json").read_text())
    assert list(data["claims"]) == ["sprung"]
    assert set(data["sensitivity"]) == set(R.SENSITIVITY)
    for v in data["sensitivity"].values():
        assert all(x in VERDICTS for x in v["verdicts"]["sprung"])
    assert data["frequency_sweep"]["peak_hz"]["sprung"]["bouc_wen"] > 1.5
    assert (out / "claims.md").exists()


def test_cli_rejects_bad_duration(tmp_path, capsys) -> None:
    from agents.cli import main

    assert main(["reproduce", "--out", str(tmp_path), "--duration", "1", "--no-progress"]) == 2
    assert "duration" in capsys.readouterr().err


def test_tie_is_neither_better_nor_poorer() -> None:
    assert not R.is_better(0.99, 1.0) and R.is_better(0.97, 1.0)
    assert not R.slightly_poorer(1.01, 1.0) and R.slightly_poorer(1.03, 1.0)
    assert not R.slightly_better(0.99, 1.0) and R.slightly_better(0.97, 1.0)
    assert R.is_better(0.99, 1.0, tie=0.0)
