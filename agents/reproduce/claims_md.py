"""``claims.md``: the claims table with the numbers and verdicts per wiring, the definitions and
rules, the measures, every check, the sensitivity of the verdicts, the small-amplitude modes and
the physics notes."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping

from ..report import atomic_write, markdown_row, markdown_table
from .claims import CLAIMS, THRESHOLDS
from .measures import DEFINITIONS
from .paper import (ALL_DAMPERS, EXCITATIONS, HYST_AMPLITUDE, HYST_FREQUENCY, HYST_VOLTAGES_TXT, LABELS, MODELS,
                    SEED_BASE, SENSITIVITY, SIM_DT, VOLTAGE, WIRING_LABELS)

__all__ = ["claims_table", "metrics_table", "write_claims_md"]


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
    head = ["claim", "paper"] + [h for w in wirings for h in (f"{w}: numbers", f"{w}: verdict")]
    body = []
    for i, c in enumerate(CLAIMS):
        cells = [c.id, c.paper]
        for w in wirings:
            cl = claims_by_wiring[w][i]
            cells += [_numbers_cell(cl, metrics_by_wiring[w]), f"**{cl['verdict']}** ({cl['passed']}/{cl['n_checks']})"]
        body.append(cells)
    return markdown_table(head, body)


def metrics_table(metrics: Mapping, wiring: str) -> str:
    """The measures of one wiring: RMS body displacement per damper and excitation, the step's
    settling time and final level, after a caption line."""
    head = ["damper", *EXCITATIONS, "step settling [s]", "step z_final [mm]"]
    body = []
    for d in ALL_DAMPERS:
        ts = metrics[d]["step"]["settling_time"]
        cells = [f"{1e3 * metrics[d][e]['rms']:.2f}" for e in EXCITATIONS]
        cells.append("not settled" if not math.isfinite(ts) else f"{ts:.2f}")
        cells.append(f"{1e3 * metrics[d]['step'].get('z_final', math.nan):.1f}")
        body.append([LABELS[d], *cells])
    caption = f"RMS body displacement [mm] ({wiring} wiring; step: about z_final from t0; noise roads: mean over seeds)"
    return "\n".join([caption, "", markdown_table(head, body)])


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
    """Write ``claims.md`` from the report :func:`agents.reproduce.reproduce` returns."""
    s = report["settings"]
    wirings = s["wirings"]
    claims = {w: report["claims"][w] for w in wirings}
    metrics = report["metrics"]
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
                markdown_table(["variant", *(f"{w}: C1-C6" for w in wirings), "changed"], [])]
        short = {"holds": "H", "partly": "P", "does not hold": "N"}
        base = " | ".join(" ".join(short[c["verdict"]] for c in claims[w]) for w in wirings)
        # by hand: claims.md has this row's empty last cell as "| |" (markdown_row would write "|  |")
        out.append(f"| base | {base} | |")
        for name, v in report["sensitivity"].items():
            cells = [" ".join(short[x] for x in v["verdicts"][w]) for w in wirings]
            ch = ", ".join(v["changed"]) or "none"
            out.append(markdown_row([f"{name}: {SENSITIVITY[name]['text']}", *cells, ch]))
        out += ["", "H = holds, P = partly, N = does not hold (claims C1..C6 in order).", ""]
    modes = report["linear_modes"]
    body = [[LABELS[d], *(", ".join(f"{m['f_n_hz']:.2f} ({m['zeta']:.2f})" for m in modes[w][d]) or "overdamped"
                          for w in wirings)] for d in ALL_DAMPERS]
    out += ["## Small-amplitude modes (linearised kernel right-hand side at rest, 5 V)", "",
            markdown_table(["damper", *(f"{w}: modes [Hz] (damping ratio)" for w in wirings)], body)]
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
    atomic_write(path, "\n".join(out) + "\n")

