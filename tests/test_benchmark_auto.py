"""The headroom benchmark: the oracle and passive_best rows, the headroom column, gains settings,
`env: {config: ...}` in suites and scenarios, the suite `auto` and the tuner (short episodes)."""

from __future__ import annotations

import csv
import json
from dataclasses import replace

import numpy as np
import pytest

from agents import benchmark as bm
from agents import controllers as ctl
from agents import headroom, tune
from agents.benchmark.cell_env import cell_config, damper_label
from agents.benchmark.cells import config_hash
from qcar_env import oracle
from qcar_env.config import EnvConfig

ISO_C = {"kind": "iso8608", "class": "C", "speed": 20.0}
FAST_ORACLE = {"agent": "oracle", "params": {"starts": ["mid", "skyhook"], "maxiter": 25, "time_limit": None}}
FAST_BEST = {"agent": "passive_best", "params": {"points": 8, "refine": 1, "refine_points": 4}}


def tiny(**kw):
    suite = {"name": "tiny_auto", "env": {"config": "auto", "episode_seconds": 0.5}, "seeds": 2,
             "scenarios": {"iso_C": {"road": ISO_C}}, "agents": ["passive", "fixed_0v", "fixed_5v"]}
    suite.update(kw)
    return suite


def run(tmp_path, suite, name="out", **kw):
    s = bm.load_suite(suite, **kw)
    return bm.run_benchmark(s, tmp_path / name, progress=False, figures=False, echo=None)


def read_csv(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def by_row(res, metric, scenario="iso_C"):
    out = {}
    for r in res.rows:
        if r["scenario"] == scenario:
            out.setdefault(f"{r['agent']}@{r['damper']}", {})[r["seed"]] = float(r[metric])
    return out


# --------------------------------------------------------------------------- the oracle row
def test_oracle_row_beats_passive_and_fixed_replays_exactly_and_is_cached(tmp_path, monkeypatch):
    suite = tiny(agents=["passive", "fixed_0v", "fixed_5v", FAST_ORACLE])
    res = run(tmp_path, suite)
    aw, tl = by_row(res, "wk_rms_body_acceleration"), by_row(res, "rms_tyre_load_ratio")
    reports = res.extras["iso_C"]["oracle@auto_mr"]["oracle"]
    assert [r["seed"] for r in reports] == [0, 1]
    for r in reports:
        s = r["seed"]
        # the replayed sequence reproduces the oracle's own a_w and tyre load
        assert aw["oracle@auto_mr"][s] == pytest.approx(r["a_w"], rel=1e-9)
        assert tl["oracle@auto_mr"][s] == pytest.approx(r["tyre_load"], rel=1e-9)
        # the limit is 1.1 x the passive suspension's tyre load on the same road (= the passive row's)
        assert r["passive_tyre_load"] == pytest.approx(tl["passive@passive"][s], rel=1e-9)
        assert r["tyre_limit"] == pytest.approx(1.1 * r["passive_tyre_load"], rel=1e-12)
        assert r["feasible"] and r["tyre_load"] <= r["tyre_limit"] * 1.001
        assert {st["start"] for st in r["starts"]} == {"mid", "skyhook"}
        assert r["wall_s"] > 0 and len(r["voltages"]) == 50
        # beats (or equals) every row that keeps the tyre limit
        for key in ("passive@passive", "fixed_0v@auto_mr", "fixed_5v@auto_mr"):
            if tl[key][s] <= r["tyre_limit"]:
                assert r["a_w"] <= aw[key][s] * (1 + 1e-9), key
        assert r["a_w"] < aw["passive@passive"][s]
    # headroom: 1 for the oracle, 0 for the baseline; the oracle's tyre limit flags fixed_0v
    sm = res.summary["iso_C"]
    assert sm["oracle@auto_mr"]["headroom"]["mean"] == 1.0
    assert sm["passive@passive"]["headroom"]["mean"] == 0.0
    aw_mean = {k: v["wk_rms_body_acceleration"]["mean"] for k, v in sm.items()}
    b, o = aw_mean["passive@passive"], aw_mean["oracle@auto_mr"]
    x = sm["fixed_5v@auto_mr"]["wk_rms_body_acceleration"]["mean"]
    assert sm["fixed_5v@auto_mr"]["headroom"]["mean"] == pytest.approx((b - x) / (b - o), rel=1e-12)
    assert sm["fixed_5v@auto_mr"]["headroom"]["mean"] < 0
    assert not sm["fixed_0v@auto_mr"]["headroom"]["tyre_ok"]
    md = (res.out_dir / "results.md").read_text()
    assert "## Oracle solves" in md and "| headroom |" in md and "headroom" in md.split("## Overview")[1]
    data = json.loads((res.out_dir / "results.json").read_text())
    assert data["overview"]["oracle@auto_mr"]["headroom"]["mean"] == 1.0
    assert "voltages" not in json.dumps(data["extras"])  # kept in the cell files only
    cell = json.loads((res.out_dir / "cells" / "oracle-auto_mr__iso_C.json").read_text())
    assert len(cell["extra"]["oracle"]) == 2
    # a second run reuses every cell: nothing is solved again
    monkeypatch.setattr(oracle, "solve", lambda *a, **k: pytest.fail("oracle solved again"))
    again = run(tmp_path, suite)
    assert (again.computed, again.reused) == (0, 4)
    assert again.extras["iso_C"]["oracle@auto_mr"]["oracle"][0]["a_w"] == reports[0]["a_w"]
    assert again.summary["iso_C"]["oracle@auto_mr"]["headroom"]["mean"] == 1.0
    # solver settings are covered by the hash
    with pytest.raises(bm.ConfigMismatchError):
        run(tmp_path, tiny(agents=["passive", "fixed_0v", "fixed_5v",
                                   {"agent": "oracle", "params": {**FAST_ORACLE["params"], "maxiter": 26}}]))


def test_no_headroom_without_oracle_row(tmp_path):
    res = run(tmp_path, tiny(agents=["passive", "fixed_5v"]))
    assert all("headroom" not in v for v in res.summary["iso_C"].values())
    assert "headroom" not in (res.out_dir / "results.md").read_text()


def test_oracle_params_and_skyhook_start():
    with pytest.raises(ValueError, match="valid starts"):
        ctl.make_agent("oracle", starts=["zero", "nope"])
    with pytest.raises(ValueError, match="valid keys"):
        ctl.make_agent("oracle", max_iter=3)
    a = ctl.make_agent("oracle", setting="auto")
    d = a.describe()
    assert d["params"]["starts"] == ("mid", "skyhook") and d["params"]["time_limit"] == 20.0
    # the skyhook start is the closed-loop sequence of skyhook_onoff with the suite's gains
    assert d["skyhook_start"]["gains"] == ctl.make_agent("skyhook_onoff", setting="auto").describe()["gains"]
    cfg = EnvConfig.from_dict(config="auto", episode_seconds=0.3)
    seq = a._skyhook_sequences(cfg, [4], [ISO_C])
    sky = ctl.make_agent("skyhook_onoff", setting="auto")
    g = sky.gains
    assert seq.shape == (1, 30) and set(np.unique(seq)) <= {g.v_low, g.v_high}
    ev = oracle.Evaluator(cfg, 4, ISO_C)
    from qcar_env.simulation import rollout

    sky.bind(list(cfg.observation), cfg)
    tr = rollout(cfg, sky, [4], roads=[ISO_C], record="control")
    assert ev(seq[0])[0] == pytest.approx(tr.a_w_rms[0, -1], rel=1e-12)  # open loop = closed loop


# --------------------------------------------------------------------------- passive_best
def test_passive_best_uses_validation_seeds_only(tmp_path):
    suite = tiny(agents=["passive", FAST_BEST], validation_seeds={"first": 1000, "count": 2})
    a = run(tmp_path, suite, "a")
    b = run(tmp_path, {**suite, "first_seed": 5}, "b")
    ra = a.extras["iso_C"]["passive_best@variable"]["passive_best"]
    rb = b.extras["iso_C"]["passive_best@variable"]["passive_best"]
    assert ra["validation_seeds"] == [1000, 1001]
    assert not set(ra["validation_seeds"]) & set(a.suite.seeds) and not set(rb["validation_seeds"]) & set(b.suite.seeds)
    assert ra["c_star"] == rb["c_star"]  # the reported seeds do not change c*
    assert 200.0 <= ra["c_star"] <= 4000.0
    assert ra["feasible"] and ra["tyre_load"] <= ra["tyre_limit"] == pytest.approx(1.1 * ra["passive_tyre_load"])
    # c* is the best feasible point of its sweep
    feas = [(aw, c) for c, aw, tl in ra["sweep"] if tl <= ra["tyre_limit"]]
    assert min(feas)[1] == ra["c_star"]
    # the reported seeds ran on the viscous damper c*
    from qcar_env.dampers import make_damper

    cfg = EnvConfig.from_dict(config="auto", episode_seconds=0.5)
    aw, tl = headroom.scores(replace(cfg, damper=make_damper({"model": "variable", "c_min": ra["c_star"],
                                                                  "c_max": ra["c_star"]})), 0.0, [0, 1], [ISO_C] * 2)
    got = by_row(a, "wk_rms_body_acceleration")["passive_best@variable"]
    np.testing.assert_allclose([got[0], got[1]], aw, rtol=1e-12)
    md = (a.out_dir / "results.md").read_text()
    assert "## Best passive damper" in md and f"{ra['c_star']:.0f}" in md


def test_validation_seeds_key():
    s = bm.load_suite(tiny())
    assert s.validation_seeds == [1000, 1001, 1002]
    # the default moves past reported seeds that reach it
    s = bm.load_suite(tiny(first_seed=999))
    assert s.validation_seeds == [1001, 1002, 1003]
    assert bm.load_suite(tiny(validation_seeds=[7, 9])).validation_seeds == [7, 9]
    with pytest.raises(ValueError, match="disjoint"):
        bm.load_suite(tiny(validation_seeds={"first": 1, "count": 3}))
    with pytest.raises(ValueError, match="valid keys"):
        bm.load_suite(tiny(validation_seeds={"start": 1}))
    # covered by the hash where a row uses them
    h = lambda v: config_hash(bm.load_suite(tiny(agents=["passive", FAST_BEST], validation_seeds=v)).resolved())
    assert h([7, 8]) != h([7, 9])


# --------------------------------------------------------------------------- gains settings
GAINS = """\
sh_add: {crossover_hz: 3.0}
add: {v_low: 0.5}
settings:
  car:
    sh_add: {v_low: 1.0}
    skyhook_onoff: {v_high: 2.0}
  other: {}
"""


def test_gains_settings(tmp_path, monkeypatch):
    f = tmp_path / "gains.yaml"
    f.write_text(GAINS)
    monkeypatch.setattr(ctl, "GAINS_FILE", f)
    assert ctl.gain_settings() == ["car", "other"]
    g = ctl.make_agent("sh_add", setting="car").gains
    assert (g.crossover_hz, g.v_low) == (3.0, 1.0)  # per-agent gains, then the setting's
    assert ctl.make_agent("sh_add").gains.v_low == 0.0
    assert ctl.make_agent("sh_add", setting="car", v_low=0.25).gains.v_low == 0.25  # overrides win
    assert ctl.make_agent("add", setting="car").gains.v_low == 0.5  # not in the setting: per-agent gains
    assert ctl.make_agent("skyhook_onoff", setting="car").gains.v_high == 2.0
    assert ctl.load_gains(setting="car")["sh_add"] == {"crossover_hz": 3.0, "v_low": 1.0}
    assert "settings" not in ctl.load_gains()
    with pytest.raises(ValueError, match=r"unknown gains setting 'nope'; valid settings: \['car', 'other'\]"):
        ctl.make_agent("add", setting="nope")
    with pytest.raises(ValueError, match="valid settings"):
        bm.load_suite({**tiny(), "gains": "nope"})
    f.write_text(GAINS.replace("skyhook_onoff: {v_high", "skyhok: {v_high"))
    with pytest.raises(ValueError, match=r"setting 'car': unknown agents \['skyhok'\]; valid agents:.*skyhook_onoff"):
        ctl.make_agent("add", setting="car")
    f.write_text(GAINS.replace("{v_high: 2.0}", "{v_hi: 2.0}"))
    with pytest.raises(ValueError, match="valid keys:.*v_high"):
        ctl.make_agent("skyhook_onoff", setting="car")
    f.write_text(GAINS + "  broken: 3\n")
    with pytest.raises(ValueError, match="'broken' must map agent names"):
        ctl.load_gains()


def test_suite_gains_key_and_row_params(tmp_path, monkeypatch):
    f = tmp_path / "gains.yaml"
    f.write_text(GAINS)
    monkeypatch.setattr(ctl, "GAINS_FILE", f)
    s = bm.load_suite(tiny(gains="car", agents=["passive", "sh_add", {"agent": "skyhook_onoff", "label": "sky",
                                                                      "params": {"v_high": 3.0}}]))
    rows = {r["label"]: r["resolved"] for r in s.resolved()["rows"]}
    assert rows["sh_add"]["gains"]["v_low"] == 1.0 and rows["sh_add"]["gains"]["crossover_hz"] == 3.0
    assert rows["sky"]["gains"]["v_high"] == 3.0  # the row's params win over the setting
    assert s.resolved()["gains"] == "car"
    assert "gains" not in bm.load_suite(tiny()).resolved()


def test_shipped_auto_setting():
    assert "auto" in ctl.gain_settings()
    auto = ctl.setting_gains("auto")
    assert set(auto) == set(tune.TUNED_LAWS)
    for law in tune.TUNED_LAWS:
        a = ctl.make_agent(law, setting="auto")
        for k, v in auto[law].items():
            assert getattr(a.gains, k) == pytest.approx(float(v))


# --------------------------------------------------------------------------- env: {config: ...}
def test_env_config_at_suite_and_scenario_level(tmp_path):
    suite = {"name": "cfgs", "env": {"episode_seconds": 0.3}, "seeds": 1, "agents": ["passive", "skyhook_onoff"],
             "scenarios": {"plain": {"road": ISO_C},
                           "car": {"road": ISO_C, "env": {"config": "auto", "episode_seconds": 0.3}}}}
    res = run(tmp_path, suite)
    rows = read_csv(res.out_dir / "results.csv")
    got = {(r["scenario"], r["agent"]): (r["vehicle"], r["damper"], r["duration"]) for r in rows}
    assert got[("plain", "skyhook_onoff")] == ("eshkabilov", "bouc_wen", "0.3")
    assert got[("car", "skyhook_onoff")] == ("passenger", "auto_mr", "0.3")
    assert got[("car", "passive")] == ("passenger", "passive", "0.3")
    s = res.suite
    cfg = cell_config(s, s.rows[1], s.scenarios[1], s.agent(s.rows[1]))
    auto = EnvConfig.from_dict(config="auto")
    assert (cfg.vehicle, cfg.damper, cfg.voltage_lag, cfg.reward) == (auto.vehicle, auto.damper, auto.voltage_lag,
                                                                       auto.reward)
    assert "auto" in s.resolved()["env_files"]  # the file's content is in the hash
    # suite level: every scenario on the auto car; a scenario's keys override the file's
    s2 = bm.load_suite({**suite, "env": {"config": "auto", "episode_seconds": 0.3},
                        "scenarios": {"a": {"road": ISO_C}, "b": {"road": ISO_C, "env": {"voltage_lag": 100.0}}}})
    c_a = cell_config(s2, s2.rows[1], s2.scenarios[0], s2.agent(s2.rows[1]))
    c_b = cell_config(s2, s2.rows[1], s2.scenarios[1], s2.agent(s2.rows[1]))
    assert c_a.vehicle == auto.vehicle and c_a.damper == auto.damper and c_a.episode_seconds == 0.3
    assert c_a.voltage_lag == auto.voltage_lag and c_b.voltage_lag == 100.0 and c_b.episode_seconds == 0.3
    with pytest.raises(ValueError, match="not found"):
        bm.load_suite({**suite, "env": {"config": "no_such_env_file"}})


def test_auto_suite():
    s = bm.load_suite("auto")
    assert s.gains == "auto" and s.seeds == [0, 1, 2] and s.validation_seeds == [1000, 1001, 1002]
    keys = {f"{r.label}@{r.damper or ''}" for r in s.rows}
    for law in tune.TUNED_LAWS:
        assert f"{law}@" in keys and f"{law}@variable" in keys
    assert {"passive@", "passive_best@", "fixed_0v@", "fixed_5v@", "oracle@"} <= keys
    assert {"ppo@", "sac@", "ppo_preview@", "sac_preview@", "mpc_preview@"} <= keys
    for label, preview in (("ppo", ()), ("ppo_preview", 10), ("mpc_preview", 10)):
        row = next(r for r in s.rows if r.label == label)
        cfg = cell_config(s, row, s.scenarios[0], s.agent(row))
        assert (len(cfg.preview) == preview) if preview else cfg.preview == ()
    assert [sc.label for sc in s.scenarios] == [f"iso_{c}_{v}kmh" for c in "BCD" for v in (36, 72, 108)] + [
        "bump", "pothole"]
    cfg = cell_config(s, s.rows[4], s.scenarios[4], s.agent(s.rows[4]))
    assert cfg.vehicle.m_s == 400.0 and damper_label(cfg.damper) == "auto_mr" and cfg.episode_seconds == 10.0
    assert s.scenarios[4].road == ISO_C and all(sc.skip == 0 for sc in s.scenarios)


# --------------------------------------------------------------------------- the tuner
def test_tuner_on_short_episodes(tmp_path):
    s = bm.load_suite(tiny(scenarios={"iso_C": {"road": ISO_C}, "iso_B": {"road": {**ISO_C, "class": "B"}},
                                      "bump": "bump"}))
    prob = tune.problem(s, seconds=0.5, seeds=[1000, 1001])
    assert prob.scenarios == ["iso_C", "iso_B"]  # random roads only
    res = tune.tune_law(prob, "skyhook_onoff", grid={"v_low": [0.0, 1.0, 2.0], "v_high": [2.0, 5.0]}, refine=1)
    best = res["best"]
    assert best["feasible"] and best["tyre_ratio"] <= 1.1
    feas = [r["objective"] for r in res["results"] if r["feasible"]]
    assert best["objective"] == min(feas) and len(res["results"]) > 5
    # a candidate scores the same alone as stacked with the others
    a = ctl.make_agent("skyhook_onoff", **best["gains"])
    a.bind(list(prob.cfg.observation), prob.cfg)
    aw, tl = tune.evaluate(prob.cfg, a, prob.seeds, prob.roads)
    assert tune._score(prob, aw, tl)["objective"] == pytest.approx(best["objective"], rel=1e-12)
    with pytest.raises(ValueError, match="reported seeds"):
        tune.problem(s, seconds=0.5, seeds=[0, 1000])


def test_write_setting_keeps_the_rest(tmp_path):
    f = tmp_path / "gains.yaml"
    f.write_text("# head comment\nadd: {v_low: 0.5}\n\nsettings:\n  # about car\n  car:\n    add: {v_low: 1.0}\n"
                 "  # about auto (old)\n  auto:\n    add: {v_low: 9.0}\n  last: {}\n")
    tune.write_setting("auto", {"add": {"v_low": 0.25, "v_high": 3.5}, "groundhook": {"v_low": 1.0}},
                       header=["tuned by test"], notes={"add": "note"}, path=f)
    text = f.read_text()
    assert text.startswith("# head comment\nadd: {v_low: 0.5}\n") and "  # about car\n  car:\n" in text
    assert "old" not in text and "  # tuned by test\n  auto:\n    add: {v_low: 0.25, v_high: 3.5}  # note\n" in text
    assert ctl.load_gains(f, setting="auto")["add"] == {"v_low": 0.25, "v_high": 3.5}
    assert ctl.load_gains(f, setting="car")["add"] == {"v_low": 1.0}
    assert ctl._gains_file(f)[1]["last"] == {}
    tune.write_setting("new", {"add": {"v_low": 2.0}}, path=f)
    assert ctl.load_gains(f, setting="new")["add"]["v_low"] == 2.0 and ctl.load_gains(f, setting="auto")
    g = tmp_path / "plain.yaml"
    g.write_text("add: {v_low: 0.5}\n")
    tune.write_setting("auto", {"add": {"v_low": 1.5}}, path=g)
    assert ctl.load_gains(g, setting="auto")["add"]["v_low"] == 1.5


def test_write_setting_of_some_laws_keeps_the_settings_other_laws(tmp_path):
    f = tmp_path / "gains.yaml"
    f.write_text("settings:\n  # tuned first\n  auto:\n    add: {v_low: 9.0}  # kept\n    pid: {kp: 1.0}\n")
    tune.write_setting("auto", {"pid": {"kp": 2.0}, "adaptive_pid": {"gamma": 3.0}}, header=["then pid"], path=f)
    gains = ctl.load_gains(f, setting="auto")
    assert gains["add"] == {"v_low": 9.0} and gains["pid"] == {"kp": 2.0} and gains["adaptive_pid"] == {"gamma": 3.0}
    text = f.read_text()
    assert "  # tuned first\n  # then pid\n  auto:\n    add: {v_low: 9.0}  # kept\n    pid: {kp: 2.0}\n" in text
    tune.write_setting("auto", {"add": {"v_low": 1.0}, "pid": {"kp": 3.0}, "adaptive_pid": {"gamma": 1.0}},
                       header=["all again"], path=f)
    assert "tuned first" not in f.read_text()  # every law re-tuned: the old header goes
