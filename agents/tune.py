"""Grid-search the classical laws' main gains for a setting and write them into the gains file.

    python -m agents.tune                          # suite auto -> settings: auto: in controllers.yaml
    python -m agents.tune --laws skyhook_onoff,add --no-write
    python -m agents.tune --seconds 5 --report /tmp/tune.json

For each law (skyhook_onoff, skyhook_continuous, groundhook, hybrid, add, sh_add, pid, adaptive_pid,
clipped_optimal) every point of a coarse grid of its main gains (``GRIDS``) runs on the suite's
*validation* seeds (``validation_seeds``, never the reported ones) of each of its random-road
(ISO 8608) scenarios, with the suite's env; then three rounds of refinement around each of the
three best feasible points so far (each gain at its value and half-way to its nearest evaluated
neighbours, all combinations). Every candidate and the
passive suspension (the vehicle's c_s, the suite's baseline) are scored by the kernel's
whole-episode ISO 2631-1 a_w and r.m.s. dynamic tyre load ratio, averaged over the seeds:

    minimise   mean over scenarios of  a_w / a_w(passive)
    subject to mean tyre load <= tyre_factor (1.1) x passive's, on every scenario

(``--constraint mean``: on the mean over the scenarios of the ratio instead). Where no point is
feasible the one with the least worst tyre-load ratio is kept and flagged. All candidates of a
law are stacked into one batched rollout (one env per candidate, scenario and seed). The chosen
gains go into ``settings: <setting>:`` of ``configs/agents/controllers.yaml`` with a comment
naming the command (``--no-write`` only prints them); the other settings keep their text.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import re
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from qcar_env.config import EnvConfig

from . import controllers as ctl

__all__ = ["GRIDS", "TUNED_LAWS", "Problem", "evaluate", "tune_law", "tune", "write_setting", "main"]

#: the laws tuned, in the order of the gains file
TUNED_LAWS: tuple[str, ...] = ("skyhook_onoff", "skyhook_continuous", "groundhook", "hybrid", "add", "sh_add", "pid",
                               "adaptive_pid", "clipped_optimal")

_V_LOW = [0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 2.5]
_V_HIGH = [1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0]
#: coarse grids of each law's main gains (the refinement adds half-way points around the best)
GRIDS: dict[str, dict[str, list[float]]] = {
    "skyhook_onoff": {"v_low": _V_LOW, "v_high": _V_HIGH},
    "groundhook": {"v_low": _V_LOW, "v_high": _V_HIGH},
    "add": {"v_low": _V_LOW, "v_high": _V_HIGH},
    "sh_add": {"crossover_hz": [0.5, 1.0, 1.5, 2.5, 4.0], "v_low": [0.0, 0.5, 1.0, 1.5, 2.0],
               "v_high": [2.0, 3.0, 5.0]},
    "skyhook_continuous": {"c_sky": [500.0, 1000.0, 2000.0, 3000.0, 4500.0, 6500.0, 9000.0, 13000.0, 20000.0,
                                     30000.0, 45000.0, 70000.0, 100000.0]},
    "hybrid": {"alpha": [0.0, 0.2, 0.4, 0.6, 0.8, 1.0],
               "gain": [1000.0, 2000.0, 3500.0, 5000.0, 7500.0, 11000.0, 16000.0, 25000.0]},
    "pid": {"kp": [1000.0, 2500.0, 5000.0, 10000.0, 20000.0, 40000.0, 80000.0],
            "ki": [0.0, 20000.0, 80000.0, 200000.0, 500000.0], "kd": [0.0, 100.0, 300.0]},
    "adaptive_pid": {"gamma": [0.0, 0.3, 1.0, 3.0], "sigma": [0.1, 0.5, 2.0], "kp": [10000.0, 40000.0],
                     "ki": [2500.0, 20000.0], "kd": [0.0, 300.0]},
    "clipped_optimal": {"q_tyre": [0.0, 1e4, 1e5, 1e6], "q_vel": [0.0, 30.0, 100.0, 1000.0],
                        "q_travel": [0.0, 400.0, 4000.0], "v_low": [0.0, 0.5, 1.0, 1.5, 2.0],
                        "v_high": [2.5, 3.5, 5.0]},
}
#: every signal a tuned law reads (the tuning env's observation)
_OBS = ("z_s", "dz_s", "z_u", "dz_u", "ddz_s", "travel", "dtravel", "voltage", "road", "force")
_LOG_KEYS = {"c_sky", "gain", "kp", "ki", "kd", "q_tyre", "q_vel", "q_travel", "crossover_hz", "r_force", "gamma",
             "sigma"}


def _valid(law: str, point: Mapping[str, float]) -> bool:
    if "v_low" in point and "v_high" in point and not point["v_low"] < point["v_high"]:
        return False
    return True


# --------------------------------------------------------------------------- evaluation
@dataclass
class Problem:
    """The tuning problem: the env config, one entry per (scenario, seed) and the passive reference."""

    cfg: EnvConfig
    scenarios: list[str]
    roads: list[Any]        # per env of one candidate: scenario-major, then seed
    seeds: list[int]
    scenario_index: np.ndarray
    passive_aw: np.ndarray  # per scenario: mean over the seeds
    passive_tl: np.ndarray
    tyre_factor: float = 1.1
    constraint: str = "max"

    @property
    def n(self) -> int:
        return len(self.roads)


class _Stack:
    """Controllers side by side: controller j drives envs [j n, (j + 1) n)."""

    def __init__(self, agents: Sequence[Any], n: int) -> None:
        self.agents = list(agents)
        self.n = n

    def reset(self, num_envs: int) -> None:
        for a in self.agents:
            a.reset(self.n)

    def act(self, obs: np.ndarray) -> np.ndarray:
        n = self.n
        return np.concatenate([a.act(obs[j * n:(j + 1) * n]) for j, a in enumerate(self.agents)])


def evaluate(cfg: EnvConfig, policy: Any, seeds: Sequence[int], roads: Sequence[Any]) -> tuple[np.ndarray, np.ndarray]:
    """(a_w, tyre load ratio) per env: the kernel's whole-episode r.m.s. values (``a_w_rms``,
    ``tyre_load_rms``) of one batched episode per (seed, road), driven by ``policy`` (None: 0 V);
    inf for an env that diverged."""
    from gymnasium.utils import seeding

    from qcar_env import kernel as K
    from qcar_env.batch import Batch, draw_episode
    from qcar_env.simulation import as_policy

    cfg = replace(cfg, info_keys=("a_w_rms", "tyre_load_rms"))  # the kernel's W_k sums
    act, reset = as_policy(policy)
    n = len(seeds)
    batch = Batch(cfg, n, K.AUTORESET_NONE, max_steps=0, energies=False)
    for i, (s, road) in enumerate(zip(seeds, roads)):
        rng, _ = seeding.np_random(int(s))
        batch.set_spec(i, draw_episode(cfg, rng, road)[0])
    batch.reset()
    reset(n)
    dead = np.zeros(n, dtype=bool)
    for _ in range(cfg.max_episode_steps):
        batch.step(np.asarray(act(batch.obs), dtype=np.float64).reshape(n))
        dead |= batch.flags[K.FLAG_TERMINATED]
    aw, tl = batch.sig[K.G_AWRMS].copy(), batch.sig[K.G_TLRMS].copy()
    aw[dead] = np.inf
    tl[dead] = np.inf
    return aw, tl


def problem(suite: Any, seconds: float | None = None, seeds: Sequence[int] | None = None, tyre_factor: float = 1.1,
            constraint: str = "max", scenarios: Sequence[str] | None = None) -> Problem:
    """The tuning problem of a benchmark suite: its ISO 8608 scenarios (or those named), its
    validation seeds (or ``seeds``), its env (``seconds``: the episode length)."""
    from qcar_env import roads as R

    from .benchmark.cell_env import scenario_env

    if constraint not in ("max", "mean"):
        raise ValueError(f"constraint must be 'max' or 'mean', got {constraint!r}")
    def random_road(sc: Any) -> bool:
        return R.resolve(sc.road, np.random.default_rng(0))["kind"] == "iso8608"

    chosen = [sc for sc in suite.scenarios if (sc.label in scenarios if scenarios else random_road(sc))]
    if not chosen:
        raise ValueError(f"no scenarios to tune on; the suite has {[sc.label for sc in suite.scenarios]}")
    envs = {json.dumps(scenario_env(suite, sc), sort_keys=True, default=str) for sc in chosen}
    if len(envs) != 1:
        raise ValueError("the tuned scenarios must share one env (they differ only in the road)")
    env = scenario_env(suite, chosen[0])
    env.pop("road", None)
    env["observation"] = list(_OBS)
    env.pop("obs_noise", None)
    if seconds is not None:
        env["episode_seconds"] = float(seconds)
    cfg = EnvConfig.from_dict(env)
    seeds = list(suite.validation_seeds if seeds is None else seeds)
    overlap = sorted(set(seeds) & set(suite.seeds))
    if overlap:
        raise ValueError(f"tuning seeds {overlap} are reported seeds of the suite")
    roads, sidx = [], []
    for j, sc in enumerate(chosen):
        roads += [sc.road] * len(seeds)
        sidx += [j] * len(seeds)
    all_seeds = seeds * len(chosen)
    from qcar_env.dampers import make_damper

    aw, tl = evaluate(replace(cfg, damper=make_damper("passive")), None, all_seeds, roads)
    sidx_a = np.asarray(sidx)
    pa = np.array([aw[sidx_a == j].mean() for j in range(len(chosen))])
    pt = np.array([tl[sidx_a == j].mean() for j in range(len(chosen))])
    return Problem(cfg, [sc.label for sc in chosen], roads, all_seeds, sidx_a, pa, pt, tyre_factor, constraint)


def _score(prob: Problem, aw: np.ndarray, tl: np.ndarray) -> dict[str, Any]:
    """Per-scenario ratios to passive, the objective and feasibility of one candidate."""
    k = len(prob.scenarios)
    ra = np.array([aw[prob.scenario_index == j].mean() for j in range(k)]) / prob.passive_aw
    rt = np.array([tl[prob.scenario_index == j].mean() for j in range(k)]) / prob.passive_tl
    worst = float(rt.max()) if prob.constraint == "max" else float(rt.mean())
    return {"objective": float(ra.mean()), "tyre_ratio": worst, "feasible": bool(worst <= prob.tyre_factor),
            "a_w_ratio": ra.tolist(), "tyre_load_ratio": rt.tolist()}


def _run(prob: Problem, law: str, points: Sequence[dict[str, float]], chunk: int = 96) -> list[dict[str, Any]]:
    out = []
    for lo in range(0, len(points), chunk):
        part = points[lo:lo + chunk]
        agents = []
        for p in part:
            a = ctl.make_agent(law, **p)
            a.bind(list(prob.cfg.observation), prob.cfg)
            agents.append(a)
        aw, tl = evaluate(prob.cfg, _Stack(agents, prob.n), prob.seeds * len(part), prob.roads * len(part))
        for j, p in enumerate(part):
            sl = slice(j * prob.n, (j + 1) * prob.n)
            out.append({"gains": dict(p), **_score(prob, aw[sl], tl[sl])})
    return out


def _best(results: Sequence[dict[str, Any]]) -> dict[str, Any]:
    ok = [r for r in results if r["feasible"]]
    if ok:
        return min(ok, key=lambda r: r["objective"])
    return min(results, key=lambda r: (r["tyre_ratio"], r["objective"]))


def _between(a: float, b: float, key: str) -> float:
    if key in _LOG_KEYS and a > 0 and b > 0:
        return float(math.sqrt(a * b))
    return 0.5 * (a + b)


def _refine(results: Sequence[dict[str, Any]], best: Mapping[str, float]) -> list[dict[str, float]]:
    """Points around ``best``: each gain at its value and half-way (geometric for the scale-like
    gains) to the nearest values evaluated so far on either side, all combinations."""
    axes = {}
    for k, v in best.items():
        vals = sorted({float(r["gains"][k]) for r in results})
        near = [v]
        lo = [x for x in vals if x < v]
        hi = [x for x in vals if x > v]
        if lo:
            near.append(_between(lo[-1], v, k))
        if hi:
            near.append(_between(v, hi[0], k))
        axes[k] = sorted(set(round(x, 6) for x in near))
    return [dict(zip(axes, c)) for c in itertools.product(*axes.values())]


def _top(results: Sequence[dict[str, Any]], k: int) -> list[dict[str, Any]]:
    ok = sorted((r for r in results if r["feasible"]), key=lambda r: r["objective"])
    return ok[:k] if ok else [_best(results)]


def tune_law(prob: Problem, law: str, grid: Mapping[str, Sequence[float]] | None = None, refine: int = 3,
             top: int = 3, echo: Any = None) -> dict[str, Any]:
    """Coarse grid, then ``refine`` rounds of refinement around the ``top`` best feasible points
    so far: the chosen point and every result."""
    grid = GRIDS[law] if grid is None else grid
    t0 = time.perf_counter()
    points = [dict(zip(grid, c)) for c in itertools.product(*grid.values())]
    points = [p for p in points if _valid(law, p)]
    results = _run(prob, law, points)
    seen = {json.dumps(r["gains"], sort_keys=True) for r in results}
    for _ in range(refine):
        more = []
        for r in _top(results, top):
            for p in _refine(results, r["gains"]):
                key = json.dumps(p, sort_keys=True)
                if _valid(law, p) and key not in seen:
                    seen.add(key)
                    more.append(p)
        if not more:
            break
        results += _run(prob, law, more)
    best = _best(results)
    out = {"law": law, "best": best, "evaluated": len(results), "seconds": time.perf_counter() - t0,
           "results": results}
    if echo:
        echo(_line(prob, out))
    return out


def _fmt_gain(v: float) -> str:
    """A gain as written to YAML: exact to the 1e-6 rounding of the refinement, always a float."""
    txt = f"{float(v):.10g}"
    return txt if any(c in txt for c in ".en") else txt + ".0"


def _gains_text(gains: Mapping[str, float]) -> str:
    return ", ".join(f"{k}: {_fmt_gain(float(v))}" for k, v in gains.items())


def _line(prob: Problem, res: Mapping[str, Any]) -> str:
    b = res["best"]
    flag = "" if b["feasible"] else "  (INFEASIBLE: no point within the tyre limit)"
    return (f"{res['law']:<20} {_gains_text(b['gains']):<48} a_w {100 * (b['objective'] - 1):+6.1f} %  "
            f"tyre {b['tyre_ratio']:.3f}x  ({res['evaluated']} points, {res['seconds']:.0f} s){flag}")


def tune(suite: str | Any = "auto", laws: Sequence[str] = TUNED_LAWS, seconds: float | None = None,
         seeds: Sequence[int] | None = None, tyre_factor: float = 1.1, constraint: str = "max",
         echo: Any = print) -> dict[str, Any]:
    """Tune ``laws`` on a suite (name or ``benchmark.Suite``): {problem summary, law -> result}."""
    from . import benchmark as bm

    s = bm.load_suite(suite, agents="passive") if not hasattr(suite, "scenarios") else suite
    for law in laws:
        if law not in GRIDS:
            raise ValueError(f"no tuning grid for {law!r}; tunable laws: {list(GRIDS)}")
    prob = problem(s, seconds, seeds, tyre_factor, constraint)
    if echo:
        echo(f"tuning on {len(prob.scenarios)} scenarios x seeds {sorted(set(prob.seeds))}, "
             f"{prob.cfg.episode_seconds:g} s episodes; passive a_w "
             + ", ".join(f"{n} {a:.3f}" for n, a in zip(prob.scenarios, prob.passive_aw)))
    out = {"suite": s.name, "scenarios": prob.scenarios, "seeds": sorted(set(prob.seeds)),
           "episode_seconds": prob.cfg.episode_seconds, "tyre_factor": tyre_factor, "constraint": constraint,
           "passive_a_w": prob.passive_aw.tolist(), "passive_tyre_load": prob.passive_tl.tolist(), "laws": {}}
    for law in laws:
        out["laws"][law] = tune_law(prob, law, echo=echo)
    return out


# --------------------------------------------------------------------------- the gains file
_SETTING_LINE = re.compile(r"^  ([A-Za-z_][\w.-]*):")


def _setting_block(setting: str, laws: Mapping[str, Mapping[str, float]], header: Sequence[str],
                   notes: Mapping[str, str]) -> list[str]:
    lines = [f"  # {h}" if h else "  #" for h in header]
    lines.append(f"  {setting}:")
    for law, gains in laws.items():
        note = f"  # {notes[law]}" if notes.get(law) else ""
        lines.append(f"    {law}: {{{_gains_text(gains)}}}{note}")
    return lines


_LAW_LINE = re.compile(r"^    ([A-Za-z_][A-Za-z0-9_]*):")


def _merged_block(old: Sequence[str], block: Sequence[str], setting: str, laws: Mapping[str, Any]) -> list[str]:
    """The new block of a setting (``_setting_block``) with the laws of its old block ``old``
    that were not re-tuned kept, in their old order; the old header lines stay above the new
    ones unless every old law was re-tuned."""
    old_laws = {m.group(1): ln for ln in old if (m := _LAW_LINE.match(ln))}
    kept = {law: ln for law, ln in old_laws.items() if law not in laws}
    if not kept:
        return list(block)
    key = block.index(f"  {setting}:")
    new_laws = {m.group(1): ln for ln in block[key + 1:] if (m := _LAW_LINE.match(ln))}
    old_header = [ln for ln in old[:next(i for i, ln in enumerate(old) if ln == f"  {setting}:")] if ln.strip()]
    order = list(old_laws) + [law for law in new_laws if law not in old_laws]
    return old_header + list(block[:key + 1]) + [new_laws.get(law, kept.get(law)) for law in order]


def write_setting(setting: str, laws: Mapping[str, Mapping[str, float]], header: Sequence[str] = (),
                  notes: Mapping[str, str] | None = None, path: str | Path | None = None) -> Path:
    """Write ``settings: <setting>:`` of the gains file (default ``controllers.yaml``): the laws
    of ``laws`` (with a trailing comment each from ``notes``) replace their lines in that
    setting's block, the block's other laws are kept with their lines (and its old header above
    the new ``header`` comment lines, unless every law of it was re-tuned); the file's other text,
    other settings included, is kept. ``settings:`` must be the file's last top-level key (it is
    appended if missing)."""
    from .report import atomic_write

    p = Path(path) if path is not None else ctl.GAINS_FILE
    text = p.read_text() if p.exists() else ""
    lines = text.splitlines()
    try:
        top = next(i for i, ln in enumerate(lines) if ln.rstrip() == f"{ctl.SETTINGS_KEY}:")
    except StopIteration:
        top = None
    block = _setting_block(setting, laws, header, notes or {})
    if top is None:
        head, body = lines, []
        while head and not head[-1].strip():
            head.pop()
        head = head + ["", f"{ctl.SETTINGS_KEY}:"]
    else:
        head, body = lines[:top + 1], lines[top + 1:]
        if any(ln and not ln.startswith((" ", "#")) for ln in body):
            raise ValueError(f"{p}: {ctl.SETTINGS_KEY!r} must be the last top-level key to be rewritten")
    # split the settings body into segments, one per setting: comment lines at indent 2 (and
    # blank lines) just above a setting's key belong to it
    segments: list[tuple[str | None, list[str]]] = [(None, [])]
    pending: list[str] = []
    for ln in body:
        m = _SETTING_LINE.match(ln)
        if m:
            segments.append((m.group(1), pending + [ln]))
            pending = []
        elif not ln.strip() or re.match(r"^  #", ln):
            pending.append(ln)
        else:
            segments[-1][1].extend(pending + [ln])
            pending = []
    segments[-1][1].extend(pending)
    out_body: list[str] = []
    placed = False
    for name, seg in segments:
        while seg and not seg[-1].strip():
            seg.pop()
        if name == setting:
            out_body += _merged_block(seg, block, setting, laws)
            placed = True
        else:
            out_body += seg
    if not placed:
        out_body += block
    new = "\n".join(head + out_body) + "\n"
    atomic_write(p, new)
    ctl.load_gains(p, setting=setting)  # still valid
    return p


# --------------------------------------------------------------------------- CLI
def _command(argv: Sequence[str]) -> str:
    return " ".join(["python -m agents.tune", *argv]).strip()


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ap = argparse.ArgumentParser(prog="python -m agents.tune", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--suite", default="auto", help="benchmark suite (default: auto)")
    ap.add_argument("--setting", default=None,
                    help="gains setting to write (default: the suite's gains, else its name)")
    ap.add_argument("--laws", default=",".join(TUNED_LAWS), help="comma-separated laws (default: all eight)")
    ap.add_argument("--seconds", type=float, default=None, help="episode length (default: the suite's)")
    ap.add_argument("--seeds", default=None,
                    help="comma-separated tuning seeds (default: the suite's validation seeds)")
    ap.add_argument("--tyre-factor", type=float, default=1.1, help="tyre-load limit vs passive (default 1.1)")
    ap.add_argument("--constraint", choices=("max", "mean"), default="max",
                    help="tyre limit on every scenario (max, default) or on the mean ratio")
    ap.add_argument("--no-write", action="store_true", help="print the gains, leave the gains file alone")
    ap.add_argument("--gains-file", default=None, help=f"gains file to write (default: {ctl.GAINS_FILE})")
    ap.add_argument("--report", default=None, help="write every evaluated point to this JSON file")
    args = ap.parse_args(argv)
    from . import benchmark as bm

    try:
        suite = bm.load_suite(args.suite, agents="passive")
        laws = [x.strip() for x in args.laws.split(",") if x.strip()]
        seeds = None if args.seeds is None else [int(x) for x in args.seeds.split(",") if x.strip()]
        t0 = time.perf_counter()
        res = tune(suite, laws, args.seconds, seeds, args.tyre_factor, args.constraint)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    wall = time.perf_counter() - t0
    print(f"done in {wall:.0f} s")
    if args.report:
        Path(args.report).write_text(json.dumps(res, indent=1))
    if not args.no_write:
        setting = args.setting or suite.gains or suite.name
        cmd = _command(argv)
        iso_c72 = next((i for i, n in enumerate(res["scenarios"]) if n == "iso_C_72kmh"), None)
        notes = {}
        for law, r in res["laws"].items():
            b = r["best"]
            note = f"a_w {100 * (b['objective'] - 1):+.1f} %, tyre <= {b['tyre_ratio']:.2f}x passive"
            if iso_c72 is not None:
                note += (f"; iso_C_72kmh a_w {100 * (b['a_w_ratio'][iso_c72] - 1):+.1f} %, "
                         f"tyre {b['tyre_load_ratio'][iso_c72]:.2f}x")
            if not b["feasible"]:
                note += " (INFEASIBLE: least tyre load)"
            notes[law] = note
        header = [f"{setting}: tuned by `{cmd}` ({time.strftime('%Y-%m-%d')}, {wall:.0f} s):",
                  f"grid search on suite {res['suite']!r}, validation seeds {res['seeds']}, "
                  f"{res['episode_seconds']:g} s episodes, scenarios",
                  f"{', '.join(res['scenarios'])}:",
                  "min mean a_w / a_w(passive) s.t. mean rms tyre load <= "
                  f"{res['tyre_factor']:g}x passive "
                  f"({'every scenario' if res['constraint'] == 'max' else 'mean ratio'}).",
                  "Comments: mean a_w change vs passive over those scenarios, worst tyre-load ratio."]
        p = write_setting(setting, {law: r["best"]["gains"] for law, r in res["laws"].items()}, header, notes,
                          args.gains_file)
        print(f"wrote settings: {setting}: -> {p}")
        if args.gains_file is None:  # check: the written setting reproduces the chosen points
            prob = problem(suite, args.seconds, seeds, args.tyre_factor, args.constraint)
            for law, r in res["laws"].items():
                a = ctl.make_agent(law, setting=setting)
                a.bind(list(prob.cfg.observation), prob.cfg)
                aw, tl = evaluate(prob.cfg, a, prob.seeds, prob.roads)
                sc = _score(prob, aw, tl)
                same = abs(sc["objective"] - r["best"]["objective"]) <= 1e-9 * r["best"]["objective"]
                print(f"  check {law:<20} a_w {100 * (sc['objective'] - 1):+6.2f} %  tyre {sc['tyre_ratio']:.4f}x"
                      f"  {'reproduced' if same else 'DIFFERS from the search'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
