"""Tests for agents.benchmark on tiny suites (1 s episodes, 2 seeds)."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from agents import benchmark as bm
from agents.benchmark.summary import t_interval
from agents.cli import main as cli_main

TINY = {
    "name": "tiny",
    "env": {"episode_seconds": 1.0},
    "seeds": 2,
    "scenarios": {
        "step": {"road": {"kind": "step", "t0": 0.2, "height": 0.02}},
        "noise": {"road": "paper_noise", "skip": 0.1},
    },
    "agents": ["passive", "fixed_5v@bingham", "skyhook_onoff", "clipped_optimal"],
}


def read_csv(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def run(tmp_path, name="out", suite=TINY, **kw):
    s = bm.load_suite(suite, **kw)
    return bm.run_benchmark(s, tmp_path / name, progress=False, figures=False, echo=None)


def test_csv_schema_and_identical_roads(tmp_path):
    res = run(tmp_path)
    rows = read_csv(res.out_dir / "results.csv")
    with open(res.out_dir / "results.csv") as fh:
        header = fh.readline().strip().split(",")
    first = ["agent", "vehicle", "damper", "scenario", "seed", "rms_body_displacement", "peak_body_displacement",
             "rms_body_acceleration", "wk_rms_body_acceleration", "rms_travel", "max_travel", "rms_tyre_load_ratio",
             "settling_time", "return"]
    assert header[:len(first)] == first
    assert len(rows) == 4 * 2 * 2  # agents x scenarios x seeds
    assert {(r["agent"], r["damper"]) for r in rows} == {
        ("passive", "passive"), ("fixed_5v", "bingham"), ("skyhook_onoff", "bouc_wen"), ("clipped_optimal", "bouc_wen")}
    # every agent sees the same road for a (scenario, seed); random roads differ across seeds
    by = {}
    for r in rows:
        by.setdefault((r["scenario"], r["seed"]), set()).add(r["road_spec"])
    assert all(len(v) == 1 for v in by.values())
    noise = [json.loads(next(iter(by[("noise", s)]))) for s in ("0", "1")]
    assert noise[0]["seed"] != noise[1]["seed"]
    # settling time only where there is a step
    assert all(math.isfinite(float(r["settling_time"])) or r["settling_time"] == "inf"
               for r in rows if r["scenario"] == "step")
    assert all(r["settling_time"] == "nan" for r in rows if r["scenario"] == "noise")
    for r in rows:
        for k in first[5:12]:
            assert math.isfinite(float(r[k]))


def test_identical_roads_same_trajectory_inputs(tmp_path):
    """Two agents' rollouts in the benchmark see the same r(t) sample by sample."""
    s = bm.load_suite(TINY)
    sc = s.scenarios[1]
    _, tr_a = bm.run_cell(s, s.rows[0], sc)
    _, tr_b = bm.run_cell(s, s.rows[2], sc)
    np.testing.assert_array_equal(tr_a["road"], tr_b["road"])
    assert not np.array_equal(tr_a["z_s"], tr_b["z_s"])


def test_outputs(tmp_path):
    s = bm.load_suite(TINY)
    res = bm.run_benchmark(s, tmp_path / "o", progress=False, figures=True, echo=None)
    out = res.out_dir
    for f in ("results.csv", "results.md", "results.json", "config.json", "improvement.png", "fig_step.png",
              "fig_noise.png", "hysteresis_bingham.png", "hysteresis_bouc_wen.png"):
        assert (out / f).exists(), f
    assert not list(out.glob("*.tmp")) and not list(out.glob(".*.tmp"))
    md = (out / "results.md").read_text()
    assert "## step" in md and "## noise" in md and "**" in md and "±" in md and "%)" in md
    data = json.loads((out / "results.json").read_text())
    import qcar_env

    assert data["version"] == qcar_env.__version__
    assert data["config_hash"] == res.config_hash
    assert data["config"]["seeds"] == [0, 1]
    assert data["config"]["rows"][3]["resolved"]["gains"]["q_acc"] == 1.0
    sm = data["summary"]["step"]["skyhook_onoff@bouc_wen"]["rms_body_displacement"]
    vals = [float(r["rms_body_displacement"]) for r in read_csv(out / "results.csv")
            if r["scenario"] == "step" and r["agent"] == "skyhook_onoff"]
    assert sm["mean"] == pytest.approx(np.mean(vals))
    # strict JSON: NaN -> null (no % for the baseline itself), inf -> "inf"
    assert data["summary"]["step"]["passive@passive"]["rms_body_displacement"]["pct_vs_baseline"] is None
    assert "NaN" not in (out / "results.json").read_text()


def test_t_interval():
    from scipy import stats

    mean, half = t_interval([1.0, 2.0, 3.0])
    assert mean == 2.0
    assert half == pytest.approx(stats.t.ppf(0.975, 2) * 1.0 / math.sqrt(3))
    assert math.isnan(t_interval([1.0])[1])


def test_resume_after_interruption(tmp_path, monkeypatch):
    fresh = run(tmp_path, "fresh")
    real = bm.run_cell
    calls = []

    def interrupted(*a, **k):
        if calls:
            raise KeyboardInterrupt("simulated interruption")
        calls.append(1)
        return real(*a, **k)

    monkeypatch.setattr(bm, "run_cell", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run(tmp_path, "resumed")
    assert len(list((tmp_path / "resumed" / "cells").glob("*.json"))) == 1
    assert not (tmp_path / "resumed" / "results.csv").exists()

    counted = []
    monkeypatch.setattr(bm, "run_cell", lambda *a, **k: counted.append(1) or real(*a, **k))
    res = run(tmp_path, "resumed")
    assert (res.computed, res.reused) == (7, 1)
    assert len(counted) == 7
    assert (tmp_path / "resumed" / "results.csv").read_text() == (tmp_path / "fresh" / "results.csv").read_text()
    # a complete re-run reuses everything
    res = run(tmp_path, "resumed")
    assert (res.computed, res.reused) == (0, 8)
    assert fresh.config_hash == res.config_hash


def test_config_mismatch_raises(tmp_path):
    run(tmp_path)
    before = (tmp_path / "out" / "results.csv").read_text()
    with pytest.raises(bm.ConfigMismatchError, match="different benchmark config"):
        run(tmp_path, seeds=3)
    with pytest.raises(ValueError, match="different benchmark config"):
        run(tmp_path, agents="passive,add")
    assert (tmp_path / "out" / "results.csv").read_text() == before


def test_unknown_agent_and_suite():
    with pytest.raises(ValueError, match="valid agents:.*skyhook_onoff"):
        bm.load_suite(TINY, agents="passive,nope")
    with pytest.raises(ValueError, match="valid suites:.*default"):
        bm.load_suite("no_such_suite")
    with pytest.raises(ValueError, match="valid keys"):
        bm.load_suite({**TINY, "agentz": []})
    with pytest.raises(ValueError, match="unknown road scenario"):
        bm.load_suite({**TINY, "scenarios": ["paper_stepp"]})
    with pytest.raises(ValueError, match="outside"):
        bm.load_suite({**TINY, "agents": ["fixed_9v"]})


def test_cli_errors_exit_2(capsys):
    assert cli_main(["benchmark", "--suite", "no_such_suite"]) == 2
    assert "valid suites" in capsys.readouterr().err
    assert cli_main(["benchmark", "--agents", "bogus"]) == 2
    assert "valid agents" in capsys.readouterr().err


def test_baseline_added_and_cli_run(tmp_path, capsys):
    import yaml

    f = tmp_path / "s.yaml"
    f.write_text(yaml.safe_dump({**TINY, "agents": ["add"], "seeds": 1}))
    rc = cli_main(["benchmark", "--suite", str(f), "--out", str(tmp_path / "cli"), "--no-figures", "--no-progress",
                   "--seeds", "2", "--first-seed", "3"])
    assert rc == 0
    out = capsys.readouterr().out
    assert "passive@passive" in out and "add@bouc_wen" in out
    rows = read_csv(tmp_path / "cli" / "results.csv")
    assert {r["agent"] for r in rows} == {"passive", "add"}
    assert {r["seed"] for r in rows} == {"3", "4"}


@pytest.mark.parametrize("name", ["default", "paper", "iso"])
def test_shipped_suites_load(name):
    s = bm.load_suite(name)
    assert s.rows[0].agent == "passive"
    assert len(s.seeds) >= 3
    if name == "paper":
        assert {r.damper for r in s.rows} >= {"bingham", "dahl", "lugre", "bouc_wen"}
        assert [sc.label for sc in s.scenarios] == ["paper_noise", "paper_step", "paper_sine_2.1",
                                                   "paper_sine_20.8", "paper_sine_noise"]


def test_plugin_registers_agent(tmp_path, monkeypatch):
    """The hook the RL rows use: a suite's `plugins` module calls register_agent at import."""
    (tmp_path / "qcar_test_plugin_mod.py").write_text(
        "from agents.controllers import FixedVoltage, FixedGains, register_agent, is_registered\n"
        "if not is_registered('plugin_const'):\n"
        "    register_agent('plugin_const', lambda volts=1.0: FixedVoltage(FixedGains(volts), name='plugin_const'))\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    from agents import controllers as ctl

    try:
        with pytest.raises(ValueError, match="valid agents"):
            bm.load_suite({**TINY, "agents": ["plugin_const"]})
        suite = {**TINY, "plugins": ["qcar_test_plugin_mod"],
                 "agents": [{"agent": "plugin_const", "params": {"volts": 2.0}}]}
        res = run(tmp_path, suite=suite)
        rows = read_csv(res.out_dir / "results.csv")
        assert {r["agent"] for r in rows} == {"passive", "plugin_const"}
        assert all(float(r["mean_voltage"]) > 1.5 for r in rows if r["agent"] == "plugin_const")
        with pytest.raises(ValueError, match="plugin module"):
            bm.load_suite({**TINY, "plugins": ["no_such_plugin_module_xyz"]})
    finally:
        ctl._REGISTRY.pop("plugin_const", None)


def test_workers_without_ray_say_how_to_install(tmp_path, monkeypatch, capsys):
    from agents import distributed

    monkeypatch.setattr(distributed, "ray_available", lambda: False)
    s = bm.load_suite(TINY)
    with pytest.raises(distributed.RayMissingError, match=r'pip install -e "\.\[ray\]"'):
        bm.run_benchmark(s, tmp_path / "o", progress=False, figures=False, echo=None, workers=2)
    assert not (tmp_path / "o").exists()
    assert cli_main(["benchmark", "--suite", "default", "--workers", "2", "--out", str(tmp_path / "c")]) == 2
    assert 'pip install -e ".[ray]"' in capsys.readouterr().err


# --------------------------------------------------------------------------- cache integrity
def _damage(cells, kind):
    """Damage one cached cell (its JSON path, or its npz for the npz kinds) the way ``kind`` says."""
    from agents.benchmark.cells import cell_checksum

    jp = sorted(cells.glob("*.json"))[DAMAGE_KINDS.index(kind)]
    npz = jp.with_suffix(".npz")
    data = json.loads(jp.read_text())
    if kind == "truncate_json":
        jp.write_bytes(jp.read_bytes()[:len(jp.read_bytes()) // 2])
    elif kind == "truncate_npz":
        npz.write_bytes(npz.read_bytes()[:len(npz.read_bytes()) // 2])
        return npz
    elif kind == "delete_npz":
        npz.unlink()
        return npz
    elif kind == "edit_number":
        data["rows"][0]["wk_rms_body_acceleration"] *= 0.5
        jp.write_text(json.dumps(data, indent=1))
    elif kind == "empty_rows":  # a valid checksum: the row count is what is wrong
        with np.load(npz) as z:
            trace = {k: z[k] for k in z.files}
        data["rows"] = []
        data["checksum"] = cell_checksum([], data.get("extra"), trace)
        jp.write_text(json.dumps(data, indent=1))
    elif kind == "no_checksum":  # as the previous version wrote them
        del data["checksum"]
        jp.write_text(json.dumps(data, indent=1))
    return jp


DAMAGE_KINDS = ["truncate_json", "truncate_npz", "edit_number", "empty_rows", "delete_npz", "no_checksum"]
REASONS = {"truncate_json": "unreadable JSON", "truncate_npz": "unreadable", "edit_number": "checksum mismatch",
           "empty_rows": "0 rows for 2 seeds", "delete_npz": "missing", "no_checksum": "no checksum"}


def test_damaged_cells_are_reported_by_path_and_recomputed(tmp_path, capsys):
    clean = run(tmp_path, "clean")
    run(tmp_path, "damaged")
    cells = tmp_path / "damaged" / "cells"
    paths = {kind: _damage(cells, kind) for kind in DAMAGE_KINDS}
    capsys.readouterr()
    res = run(tmp_path, "damaged")
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = [line for line in err.splitlines() if "damaged" in line]
    assert len(lines) == len(DAMAGE_KINDS)
    for kind, path in paths.items():
        line = next(line for line in lines if line.startswith(f"{path}: "))
        assert f"damaged ({REASONS[kind]}" in line and line.endswith(", recomputing"), line
    assert (res.computed, res.reused) == (len(DAMAGE_KINDS), 8 - len(DAMAGE_KINDS))
    assert (res.out_dir / "results.csv").read_text() == (clean.out_dir / "results.csv").read_text()
    # the recomputed cells were stored again, whole
    res = run(tmp_path, "damaged")
    assert (res.computed, res.reused) == (0, 8)
    assert "damaged" not in capsys.readouterr().err


def test_cell_of_another_config_still_raises(tmp_path):
    run(tmp_path)
    jp = sorted((tmp_path / "out" / "cells").glob("*.json"))[0]
    data = json.loads(jp.read_text())
    data["cell_hash"] = "0" * 16
    jp.write_text(json.dumps(data))
    with pytest.raises(bm.ConfigMismatchError, match="different config"):
        run(tmp_path)


def test_computed_cell_with_wrong_rows_raises_naming_it(tmp_path, monkeypatch):
    real = bm.run_cell

    def one_row_short(*a, **k):
        rows, trace = real(*a, **k)
        return rows[:1], trace

    monkeypatch.setattr(bm, "run_cell", one_row_short)
    with pytest.raises(ValueError, match=r"cell passive@passive__step: 1 rows for 2 seeds"):
        run(tmp_path)
    assert not list((tmp_path / "out" / "cells").glob("*.json"))
    assert not (tmp_path / "out" / "results.csv").exists()


def test_ctrl_c_in_the_cli_says_what_is_saved_and_exits_130(tmp_path, monkeypatch, capsys):
    import yaml

    f = tmp_path / "s.yaml"
    f.write_text(yaml.safe_dump(TINY))
    real = bm.run_cell
    calls = []

    def interrupted(*a, **k):
        if calls:
            raise KeyboardInterrupt
        calls.append(1)
        return real(*a, **k)

    monkeypatch.setattr(bm, "run_cell", interrupted)
    out = tmp_path / "cli"
    rc = cli_main(["benchmark", "--suite", str(f), "--out", str(out), "--no-figures", "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 130
    assert "Traceback" not in err
    said = [line for line in err.splitlines() if line.strip()]
    assert said == [f"qcar benchmark: interrupted; 1 of 8 cells saved in {out / 'cells'}; the same command "
                    "resumes from them"]
    assert len(list((out / "cells").glob("*.json"))) == 1
    monkeypatch.setattr(bm, "run_cell", real)
    res = run(tmp_path, "cli", suite=str(f))
    assert (res.computed, res.reused) == (7, 1)


# --------------------------------------------------------------------------- terminal tables
def _fake_summary(suite_name, seeds=3):
    """A summary of made-up metrics with the row keys of a shipped suite (``summarize_results``)."""
    from agents.benchmark.cell_env import cell_config, damper_label
    from agents.benchmark.summary import EXTRA_METRICS, MAIN_METRICS, oracle_labels, summarize_results

    s = bm.load_suite(suite_name)
    rng = np.random.default_rng(0)
    rows = []
    for sc in s.scenarios[:2]:
        for j, r in enumerate(s.rows):
            damper = damper_label(cell_config(s, r, sc, s.agent(r)).damper)
            for seed in range(seeds):
                big = 25.0 if j == 3 else 1.0  # a row far off, as `add` is in the default suite
                m = {k: float(rng.uniform(0.1, 2.0)) * big for k in (*MAIN_METRICS, *EXTRA_METRICS)}
                m["return"] = -float(rng.uniform(1e3, 6e5))
                m["settling_time"] = math.inf if j in (0, 5) else m["settling_time"]
                if sc is s.scenarios[1]:
                    m["settling_time"] = math.nan
                rows.append({"agent": r.label, "damper": damper, "scenario": sc.label, "seed": seed, **m})
    return s, summarize_results(rows, s.baseline, oracle=oracle_labels(s))


@pytest.mark.parametrize("name", ["default", "auto"])
def test_terminal_table_fits_100_columns_with_a_legend(name):
    from agents.benchmark.tables import COMPACT, DISPLAY, SYMBOLS, terminal_legend, terminal_table
    from agents.benchmark.summary import MAIN_METRICS

    s, summary = _fake_summary(name)
    assert ("oracle" in {r.agent for r in s.rows}) == (name == "auto")
    tables = [terminal_table(summary, sc.label) for sc in s.scenarios[:2]]
    legend = terminal_legend(tables, s.baseline)
    for text in (*tables, legend):
        assert max(len(line) for line in text.splitlines()) <= 100, text
    head = tables[0].splitlines()[0]
    assert ("headroom" in head) == (name == "auto")
    assert "settle" in head and "settle" not in tables[1].splitlines()[0]  # no step, no settling column
    flat = " ".join(legend.split())  # wrapped at 100 columns
    for _, h, _, _ in COMPACT:
        if h in head:
            assert f"{h}: " in flat
    bodies = "\n".join(line for t in tables for line in t.splitlines()[2:])
    for sym in SYMBOLS:
        shown = sym in bodies if sym != "*" else "*" in bodies
        assert (f"{sym} " in flat) == shown, (sym, legend)
    assert "∞" in bodies  # the rows that never settled
    wide = [terminal_table(summary, sc.label, wide=True) for sc in s.scenarios[:2]]
    wide_head = wide[0].splitlines()[0]
    assert all(DISPLAY[m][0] in wide_head for m in MAIN_METRICS)
    assert "return" not in head and max(len(line) for line in wide[0].splitlines()) > 100
    assert "(±x%)" in terminal_legend(wide, s.baseline, wide=True)


def test_cli_wide_flag(tmp_path, capsys):
    import yaml

    f = tmp_path / "s.yaml"
    f.write_text(yaml.safe_dump({**TINY, "agents": ["skyhook_onoff"]}))
    args = ["benchmark", "--suite", str(f), "--out", str(tmp_path / "w"), "--no-figures", "--no-progress"]
    assert cli_main(args) == 0
    narrow = capsys.readouterr().out
    assert cli_main(args + ["--wide"]) == 0
    wide = capsys.readouterr().out
    assert "return" in wide and "return" not in narrow
    assert "* best in its column" in narrow and "(±x%)" in wide


def test_cell_with_numpy_values_round_trips_through_its_checksum(tmp_path):
    """What run_cell and the oracle store (NumPy scalars and arrays, NaN, inf) loads back verified."""
    from agents.benchmark.cells import DamagedCellError, load_cell, save_cell

    rows = [{"agent": "a", "scenario": "s", "seed": i, "x": np.float64(0.1 * i), "settling_time": math.inf,
             "nan": math.nan} for i in range(2)]
    extra = {"oracle": [{"voltages": np.linspace(0.0, 5.0, 7).astype(np.float32), "a_w": np.float64(1 / 3)}]}
    trace = {"t": np.arange(5, dtype=np.float32), "z_s": np.ones(5, dtype=np.float32)}
    save_cell(tmp_path, "a@d__s", "h" * 16, rows, trace, extra=extra)
    got_extra = {}
    got_rows, got_trace = load_cell(tmp_path, "a@d__s", "h" * 16, got_extra)
    assert [r["x"] for r in got_rows] == [0.0, 0.1] and math.isinf(got_rows[0]["settling_time"])
    assert got_extra["oracle"][0]["voltages"] == pytest.approx(np.linspace(0.0, 5.0, 7).tolist())
    np.testing.assert_array_equal(got_trace["z_s"], trace["z_s"])
    # the trace is covered too: other arrays under the same rows are caught
    np.savez(tmp_path / "a-d__s.npz", t=np.arange(5, dtype=np.float32), z_s=np.zeros(5, dtype=np.float32))
    with pytest.raises(DamagedCellError, match="checksum mismatch"):
        load_cell(tmp_path, "a@d__s", "h" * 16)


def test_a_cell_without_checksum_is_stale_for_the_benchmark_only(tmp_path):
    """The benchmark recomputes a previous version's cell; a plain load (``qcar plot``) reads it."""
    from agents.benchmark.cells import StaleCellError, load_cell, save_cell

    rows = [{"agent": "a", "scenario": "s", "seed": 0, "x": 1.0}]
    save_cell(tmp_path, "a@d__s", "h" * 16, rows, {"t": np.arange(3, dtype=np.float32)})
    jp = tmp_path / "a-d__s.json"
    data = json.loads(jp.read_text())
    del data["checksum"]
    jp.write_text(json.dumps(data))
    assert load_cell(tmp_path, "a@d__s", "h" * 16)[0] == rows
    with pytest.raises(StaleCellError, match=r"a-d__s\.json: damaged \(no checksum"):
        load_cell(tmp_path, "a@d__s", "h" * 16, require_checksum=True)
