"""Damper identification (``qcar_env.identify``, ``qcar identify``).

- every model recovers its own default free parameters (started at truth x 1.3 / 0.7) from
  synthetic records at three voltages: noise-free within 2 %, with 2 % noise within 10 %, with finite
  95 % intervals that hold the truth;
- the Bouc-Wen form fitted to the Spencer et al. (1997) damper's 0 / 1 / 2.25 V loops;
- record validation (ValueError naming the column), unknown names, CSV round trip, the CLI;
- the shipped ``auto_mr`` preset meets its design criteria (c_eq computed here from
  ``dampers.response``) and the config's identification reproduces it.
"""

from __future__ import annotations

import json
import math
from dataclasses import fields

import numpy as np
import pytest

from agents.cli import main as cli_main
from qcar_env import identify as idf
from qcar_env.config import CONFIG_DIR
from qcar_env.dampers import DAMPERS, BoucWenParams, make_damper, response

MODELS = [m for m in ("bingham", "dahl", "lugre", "bouc_wen", "spencer", "variable") if m in DAMPERS]
#: the truth per model: the class defaults (published tables), except Bouc-Wen, whose Table 5
#: (gamma = 1, y_ss = 1.2 m) is a linear spring at cm strokes (gamma, k0 not identifiable): a
#: vehicle-scale set instead
TRUTH = {m: make_damper(m) for m in MODELS}
TRUTH["bouc_wen"] = BoucWenParams(gamma=4e4, a=1.0, k0=2000.0, c0a=250.0, c0b=250.0, alpha_a=5000.0,
                                  alpha_b=23000.0)
#: (amplitude [m], frequency [Hz]) per model: Dahl's w saturates over ~1/rho = 4 cm
STROKE = {"dahl": (0.03, 1.0), "spencer": (0.015, 2.5)}
AUTO_MR = CONFIG_DIR / "identify" / "auto_mr.yaml"
SPENCER_BW = CONFIG_DIR / "identify" / "spencer_bouc_wen.yaml"


def _records(model, noise=0.0, seed=0):
    truth = TRUTH[model]
    amp, freq = STROKE.get(model, (0.01, 2.0))
    vmax = type(truth).v_max
    return idf.synthesize(truth, [0.0, vmax / 2, vmax], amplitude=amp, frequency=freq, cycles=2, dt=1e-3,
                          noise=noise, rng=seed)


def _x0(model):
    truth = TRUTH[model]
    return {k: getattr(truth, k) * (1.3 if i % 2 == 0 else 0.7) for i, k in enumerate(idf.DEFAULT_FREE[model])}


@pytest.fixture(scope="module")
def fits():
    """model -> (noise-free fit, 2 %-noise fit)."""
    out = {}
    for m in MODELS:
        clean = idf.fit(TRUTH[m], _records(m), x0=_x0(m), starts=1)
        noisy = idf.fit(TRUTH[m], _records(m, noise=0.02, seed=1), x0=_x0(m), starts=2, seed=0)
        out[m] = (clean, noisy)
    return out


def _rel_errors(model, res):
    truth = TRUTH[model]
    return {k: abs(res.values[k] - getattr(truth, k)) / abs(getattr(truth, k)) for k in res.free}


@pytest.mark.parametrize("model", MODELS)
def test_recovers_own_parameters(fits, model):
    clean, noisy = fits[model]
    assert clean.free == idf.DEFAULT_FREE[model]
    assert any(abs(v - getattr(TRUTH[model], k)) > 0.2 * abs(getattr(TRUTH[model], k))
               for k, v in clean.starts[0]["x0"].items())  # started away from the truth
    err = _rel_errors(model, clean)
    assert max(err.values()) < 0.02, err
    assert clean.rel_rms < 1e-3
    err = _rel_errors(model, noisy)
    assert max(err.values()) < 0.10, err
    assert 0.015 < noisy.rel_rms < 0.025  # the noise level
    for k in noisy.free:
        assert noisy.stderr[k] is not None and math.isfinite(noisy.stderr[k]) and noisy.stderr[k] > 0
        lo, hi = noisy.ci95[k]
        assert math.isfinite(lo) and math.isfinite(hi) and lo < noisy.values[k] < hi


def test_confidence_intervals_contain_truth(fits):
    # all of the Bouc-Wen fit's six, and (95 % each) nearly all of every model's together
    inside = []
    for m in MODELS:
        noisy = fits[m][1]
        hits = [noisy.ci95[k][0] <= getattr(TRUTH[m], k) <= noisy.ci95[k][1] for k in noisy.free]
        if m == "bouc_wen":
            assert all(hits), noisy.ci95
        inside += hits
    assert np.mean(inside) >= 0.8, inside


def test_result_dict_and_report(fits):
    res = fits["bouc_wen"][1]
    d = json.loads(json.dumps(res.to_dict(), allow_nan=False))
    assert d["model"] == "bouc_wen" and d["free"] == list(res.free)
    assert d["params"]["n"] == 2.0 and d["fixed"]["beta"] == 0.0
    assert [v["voltage"] for v in d["voltages"]] == [0.0, 2.5, 5.0]
    assert len(d["records"]) == 3 and len(d["starts"]) == 2 and d["starts"][d["best"]]["success"]
    rep = res.report()
    assert "| alpha_b |" in rep and "95 % interval" in rep and "| 5 | 1 |" in rep


def test_spencer_loops_with_bouc_wen(tmp_path):
    """Spencer et al. (1997) test: 2.5 Hz, +-15 mm, 0 / 1 / 2.25 V, fitted with the Bouc-Wen form
    (configs/identify/spencer_bouc_wen.yaml).

    The Bouc-Wen form cannot reach 5 % on the field-on loops: the Spencer damper locks (ẏ = ẋ)
    while |ẋ| < α(u) z_ss / c1 (0.038 m/s at 2.25 V), so its force crosses zero on a steep ramp
    centred on the velocity reversal, while the Bouc-Wen variable can only switch after the
    reversal (docs/identification.md). These are the measured levels (1.3, 6.2, 10.0 %)."""
    res, recs = idf.identify(SPENCER_BW, starts=1)
    assert [r.name for r in recs] == ["2.5Hz_15mm_0V", "2.5Hz_15mm_1V", "2.5Hz_15mm_2.25V"]
    rel = {v["voltage"]: v["rel_rms"] for v in res.voltages}
    assert rel[0.0] <= 0.02 and rel[1.0] <= 0.07 and rel[2.25] <= 0.11, rel
    assert res.rel_rms <= 0.07
    assert res.at_bound == ("gamma",)  # the data ask for an immediate switch
    assert all(res.ci95[k] is not None for k in res.free if k != "gamma")
    path = idf.plot_fit(res, recs, tmp_path / "spencer.png")
    assert path.stat().st_size > 10_000


def test_non_identifiable_combination_is_flagged():
    # A, gamma and alpha act only through A/gamma-scaled products: freeing all three is degenerate
    recs = idf.synthesize(TRUTH["bouc_wen"], [0.0, 5.0], noise=0.02, rng=1)
    res = idf.fit(TRUTH["bouc_wen"], recs, free=("gamma", "a", "alpha_a", "alpha_b", "c0a"),
                  x0={"gamma": 5e4, "a": 1.2}, starts=1)
    assert all(res.stderr[k] is None for k in ("gamma", "a", "alpha_a", "alpha_b"))
    assert res.stderr["c0a"] is not None and res.rel_rms < 0.021
    assert "not identifiable" in res.report()


# --------------------------------------------------------------------------- validation

def _arrays(n=100):
    t = np.arange(n) * 1e-3
    return t, 0.01 * np.sin(2 * np.pi * 2 * t), np.full(n, 1.0), 100.0 * np.cos(2 * np.pi * 2 * t)


@pytest.mark.parametrize("mutate, message", [
    (lambda a: a[3].__setitem__(slice(5, 8), np.nan), "column 'force' has 3 NaN values"),
    (lambda a: a[1].__setitem__(7, np.inf), "column 'displacement' has 1 infinite value"),
    (lambda a: a[2].__setitem__(0, np.nan), "column 'voltage' has 1 NaN value"),
    (lambda a: a.__setitem__(3, a[3][:-4]), "column 'force' has 96 values but column 't' has 100"),
    (lambda a: a.__setitem__(2, a[2][:50]), "column 'voltage' has 50 values"),
    (lambda a: a.__setitem__(0, a[0][:10]), "column 't' has 10 samples, at least 20"),
    (lambda a: a[0].__setitem__(50, a[0][49]), "column 't' is not increasing"),
    (lambda a: a[0].__setitem__(slice(50, None), a[0][50:] + 5e-4), "column 't' is not uniformly spaced"),
])
def test_bad_records_name_the_column(mutate, message):
    a = list(_arrays())
    mutate(a)
    with pytest.raises(ValueError, match=r"record 2: " + message.replace("(", r"\(")):
        idf.Record(*a, name="2")


def test_record_constant_voltage_and_read_only():
    t, x, _, f = _arrays()
    r = idf.Record(t, x, 2.5, f)
    assert r.level == 2.5 and r.voltage.shape == t.shape and r.n == 100 and abs(r.dt - 1e-3) < 1e-15
    with pytest.raises(ValueError):
        r.force[0] = 1.0


def test_unknown_names():
    recs = _records("bingham")[:1]
    with pytest.raises(ValueError, match=r"unknown damper 'nope'.*bouc_wen"):
        idf.fit("nope", recs)
    with pytest.raises(ValueError, match=r"unknown parameter 'foo' for model 'bingham'; valid: \['c0', 'f0'"):
        idf.fit("bingham", recs, free=("c0", "foo"))
    with pytest.raises(ValueError, match=r"'beta' of model 'spencer' is tied to 'gamma'"):
        idf.fit("spencer", recs, free="beta")
    with pytest.raises(ValueError, match=r"'n' of model 'spencer' is fixed"):
        idf.fit("spencer", recs, free=["gamma", "n"])
    with pytest.raises(ValueError, match=r"unknown bounds parameter 'zeta'"):
        idf.fit("bingham", recs, bounds={"zeta": (0, 1)})
    with pytest.raises(ValueError, match=r"x0 parameter 'v_eps' is not free"):
        idf.fit("bingham", recs, x0={"v_eps": 0.02})
    with pytest.raises(ValueError, match=r"start value c0 = 1e\+06 is outside its bounds"):
        idf.fit("bingham", recs, x0={"c0": 1e6})
    with pytest.raises(ValueError, match=r"passive damper has no parameters"):
        idf.fit("passive", recs)


def test_spencer_tie_is_kept():
    recs = _records("spencer")[:2]
    res = idf.fit("spencer", recs, free=("gamma", "c0a"), x0={"gamma": 4e6}, starts=1)
    assert res.params.beta == res.params.gamma and res.fixed["beta"] == res.params.gamma


def test_synthesize_is_seeded():
    a = idf.synthesize("bouc_wen", [0.0, 5.0], noise=0.02, rng=7)
    b = idf.synthesize("bouc_wen", [0.0, 5.0], noise=0.02, rng=np.random.default_rng(7))
    assert [r.name for r in a] == ["2Hz_10mm_0V", "2Hz_10mm_5V"]
    assert all(np.array_equal(ra.force, rb.force) for ra, rb in zip(a, b))
    clean = idf.synthesize("bouc_wen", [5.0])[0]
    assert np.array_equal(clean.force, response("bouc_wen", clean.displacement, 5.0, 1e-3))
    rel = np.std(a[1].force - clean.force) / clean.rms_force
    assert 0.015 < rel < 0.025


# --------------------------------------------------------------------------- CSV and CLI

def test_csv_round_trip(tmp_path):
    recs = _records("dahl", noise=0.01)
    path = idf.save_records(recs, tmp_path / "dahl.csv")
    back = idf.load_records(path)
    assert [r.name for r in back] == [r.name for r in recs]
    for a, b in zip(recs, back):
        for col in ("t", "displacement", "voltage", "force"):
            assert np.array_equal(getattr(a, col), getattr(b, col))
    # one record without a record column; comments are skipped
    t, x, u, f = _arrays()
    single = tmp_path / "single.csv"
    single.write_text("# rig run 1\nt,displacement,voltage,force\n" +
                      "".join(",".join(repr(float(v)) for v in row) + "\n" for row in zip(t, x, u, f)))
    (r,) = idf.load_records(single)
    assert r.n == 100 and np.array_equal(r.force, f)


def test_csv_errors_name_the_column(tmp_path):
    bad = tmp_path / "bad.csv"
    t, x, u, f = _arrays()
    rows = [f"{k},{float(a)!r},{float(b)!r},{float(c)!r},{'' if 10 <= i < 13 and k == 'b' else repr(float(d))}"
            for k in ("a", "b") for i, (a, b, c, d) in enumerate(zip(t, x, u, f))]
    bad.write_text("record,t,displacement,voltage,force\n" + "\n".join(rows) + "\n")
    with pytest.raises(ValueError, match=r"bad.csv: record b: column 'force' has 3 NaN values"):
        idf.load_records(bad)
    bad.write_text("t,displacement,force\n0,0,0\n")
    with pytest.raises(ValueError, match=r"missing column 'voltage'"):
        idf.load_records(bad)
    bad.write_text("t,displacement,voltage,force\n0,0,x,0\n")
    with pytest.raises(ValueError, match=r"line 2: column 'voltage' holds 'x'"):
        idf.load_records(bad)


def test_cli_on_a_csv(tmp_path, capsys):
    csv_path = idf.save_records(_records("bingham", noise=0.01, seed=3), tmp_path / "rig.csv")
    out = tmp_path / "out"
    rc = cli_main(["identify", "--model", "bingham", "--data", str(csv_path), "--free", "c0,fc_a,fc_b",
                   "--starts", "2", "--seed", "1", "--out", str(out)])
    assert rc == 0
    printed = capsys.readouterr().out
    assert "## bingham: bingham fitted to 3 records" in printed and "| fc_b |" in printed
    for name in ("fit.json", "report.md", "fit.png"):
        assert (out / name).stat().st_size > 100
    d = json.loads((out / "fit.json").read_text())
    assert d["fit"]["free"] == ["c0", "fc_a", "fc_b"] and len(d["fit"]["starts"]) == 2
    assert abs(d["fit"]["values"]["fc_b"] - 16.0) < 0.5
    # errors are ValueErrors, printed by the CLI
    bad = tmp_path / "short.csv"
    bad.write_text("t,displacement,voltage,force\n0,0,0,0\n0.001,0,0,0\n")
    assert cli_main(["identify", "--model", "bingham", "--data", str(bad), "--out", str(out)]) == 2
    assert "column 't' has 2 samples" in capsys.readouterr().err
    assert cli_main(["identify", "--model", "bingham", "--data", str(csv_path), "--free", "c0,zz"]) == 2
    assert "unknown parameter 'zz'" in capsys.readouterr().err


# --------------------------------------------------------------------------- auto_mr

def _c_eq(damper, velocity, voltage, frequency=1.5, cycles=3, dt=1e-3):
    """Energy-equivalent damping from dampers.response over the last cycle of a sine stroke."""
    w = 2 * math.pi * frequency
    amp = velocity / w
    n = int(round(1 / (frequency * dt)))
    t = np.arange(cycles * n + 1) * dt
    x = amp * np.sin(w * t)
    f = response(damper, x, voltage, dt)
    xl, fl = x[-n - 1:], f[-n - 1:]
    energy = np.sum(0.5 * (fl[1:] + fl[:-1]) * np.diff(xl))
    return energy / (math.pi * w * amp ** 2), np.abs(fl).max()


def test_auto_mr_preset_meets_the_design_criteria():
    p = make_damper("auto_mr")
    assert isinstance(p, BoucWenParams) and p.n == 2.0 and p.beta == 0.0 and type(p).v_max == 5.0
    y_ss = math.sqrt(p.a / p.gamma)
    assert 2 * p.gamma * y_ss * 2.0 * 1e-3 < 1.0  # non-stiff for RK4 at 1 ms up to 2 m/s
    for v in (0.1, 0.2, 0.3):
        c0, _ = _c_eq(p, v, 0.0)
        c5, _ = _c_eq(p, v, 5.0)
        assert c0 <= 600.0, (v, c0)
        assert c5 >= 3000.0, (v, c5)
        assert abs(c5 - idf.equivalent_damping(p, v, 5.0)) < 1e-6 * c5
    _, peak5 = _c_eq(p, 1.0, 5.0)
    _, peak0 = _c_eq(p, 1.0, 0.0)
    assert peak5 <= 4000.0
    assert 6.0 <= peak5 / peak0 <= 15.0  # production MR dampers: roughly 10:1 at high speed


def test_auto_mr_config_reproduces_the_preset(tmp_path, capsys):
    out = tmp_path / "auto_mr"
    assert cli_main(["identify", "--config", str(AUTO_MR), "--starts", "1", "--out", str(out)]) == 0
    assert "### Design table" in capsys.readouterr().out
    d = json.loads((out / "fit.json").read_text())
    shipped = make_damper("auto_mr")
    for f in fields(shipped):
        got = d["fit"]["params"][f.name]
        want = getattr(shipped, f.name)
        assert abs(got - want) <= 0.01 * abs(want) + 1e-9, (f.name, got, want)
    assert d["design"]["fit"]["c_eq"]["0.0"][1] <= 600.0
    assert (out / "fit.png").is_file() and (out / "report.md").is_file()
