"""The damper and road registries: codes, packed rows and compiled dispatch derived from one table
each; unknown codes refused; a damper model and a road kind added the documented way (a module,
one registry line) step in the single and the vector env; the cache guard that keeps numba's
cache true to the inlined sources."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest

import qcar_env
from qcar_env import _cache, kernel
from qcar_env.dampers import DAMPERS, make_damper
from qcar_env.dampers import registry
from qcar_env.dampers.core import response_kernel
from qcar_env.roads import core as road_core
from qcar_env.roads import registry as road_registry


def test_codes_names_and_rows_derive_from_the_table():
    assert list(registry.CODES) == [m.name for m in registry.MODELS] == list(DAMPERS)
    assert [registry.CODES[m.name] for m in registry.MODELS] == list(range(len(registry.MODELS)))
    for m in registry.MODELS:
        p = m.params()
        row = p.pack()
        assert row[0] == registry.CODES[m.name] and row.size == 1 + len(m.row_names) <= kernel.N_DAMPER
        assert all(row[1 + i] == getattr(p, name) for i, name in enumerate(m.row_names))
        if m.row is None:
            assert m.row_names == tuple(f.name for f in fields(m.params))
    v = make_damper({"model": "variable", "c_min": 200.0, "c_max": 3200.0})
    assert list(v.pack()) == [registry.CODES["variable"], 200.0, 600.0]  # (c_max - c_min) / v_max


def test_variants_follow_the_specialisations():
    bw = make_damper("bouc_wen").pack()
    assert registry.variant(bw) == registry.SPECIALISED + registry.CODES["bouc_wen"]
    assert registry.variant(bw, ("n",)) == registry.CODES["bouc_wen"]  # a randomised n is not a constant
    assert registry.variant(make_damper({"model": "bouc_wen", "n": 1.5}).pack()) == registry.CODES["bouc_wen"]
    assert registry.specialisation(registry.SPECIALISED + registry.CODES["bouc_wen"]) == (
        registry.CODES["bouc_wen"], {1 + registry.MODELS[registry.CODES["bouc_wen"]].row_names.index("n"): 2.0})
    specialised = {registry.SPECIALISED + registry.CODES["bouc_wen"]}
    assert set(registry.VARIANTS) == set(range(len(registry.MODELS))) | specialised


def test_unknown_codes_raise():
    with pytest.raises(ValueError, match="unknown damper model code 99.*valid codes"):
        registry.variant(np.array([99.0, 1.0]))
    with pytest.raises(ValueError, match="unknown damper model code 2.5"):
        registry.model_of(2.5)
    with pytest.raises(ValueError, match="unknown damper specialisation 99"):
        kernel.stepper(99)
    with pytest.raises(ValueError, match="not a registered damper model"):
        registry.pack(qcar_env.VehicleParams())
    # the compiled run-time dispatch has no default model: an unknown code gives NaN, not a force
    force, _ = response_kernel(np.array([99.0, 1.0, 1.0, 1.0, 1.0, 1.0]), np.linspace(0.0, 0.01, 5), np.zeros(5),
                               0.01, 2)
    assert np.isnan(force).all()
    ok, _ = response_kernel(make_damper("bingham").pack(), np.linspace(0.0, 0.01, 5), np.zeros(5), 0.01, 2)
    assert np.isfinite(ok).all()


def test_road_codes_and_components_derive_from_the_table():
    names = [c.name for c in road_registry.COMPONENTS]
    assert road_registry.CODES == {n: 1 + i for i, n in enumerate(names)}
    assert road_registry.FILTERED == road_registry.CODES["iso_filtered"] and road_registry.NONE == 0
    row = qcar_env.roads.pack(qcar_env.roads.resolve({"kind": "bump", "height": 0.05, "length": 0.5, "speed": 10.0,
                                                      "position": 2.0}))
    assert row[:5].tolist() == road_registry.component("haversine", height=0.05, length=0.5, speed=10.0,
                                                       position=2.0)
    assert row[:5].tolist() == [road_registry.CODES["haversine"], 0.05, 0.5, 10.0, 2.0]
    with pytest.raises(ValueError, match="takes \\['amplitude', 'frequency', 'phase'\\]"):
        road_registry.component("sine", amplitude=1.0)
    with pytest.raises(ValueError, match="unknown road component kind 'ramp'"):
        road_registry.component("ramp", rate=1.0)


def test_unknown_road_codes_raise_or_give_nan():
    with pytest.raises(ValueError, match="unknown road component code 42.*valid codes"):
        road_registry.component_of(42)
    row = np.zeros(road_core.ROAD_WIDTH)
    road_registry.check_row(row, road_core.COMPONENT)
    row[road_core.COMPONENT] = 42.0
    with pytest.raises(ValueError, match="unknown road component code 42"):
        road_registry.check_row(row, road_core.COMPONENT)
    # compiled: NaN, not a haversine bump (the former fall-through)
    assert np.isnan(road_core.road_eval(row, 0.5, 0.0, 1.0, 0.0, 1.0, 0.5)).all()
    out = np.zeros(6 * 2)
    road_core.fill_at(row, 0, 0, 0.0, 1e-3, 2, out, 0, 1, np.zeros(2), 0, True)
    assert np.isnan(out).all()
    assert road_core.fill_window(row) == (-np.inf, np.inf)


def test_a_batch_refuses_spec_rows_it_would_run_as_nan_or_as_another_model():
    from qcar_env.batch import Batch, draw_episode
    from qcar_env.config import EnvConfig

    cfg = EnvConfig.from_dict(road="bump", randomize={"damper": {"k0": {"uniform": [200.0, 400.0]}}})
    b = Batch(cfg, 2)
    row, _ = draw_episode(cfg, np.random.default_rng(0))
    b.set_spec(0, row)
    road = kernel.N_PLANT + kernel.N_DAMPER
    bad = row.copy()
    bad[road + road_core.COMPONENT] = 42.0
    with pytest.raises(ValueError, match="unknown road component code 42"):
        b.set_spec(1, bad, pending=True)
    bad = row.copy()
    bad[kernel.N_PLANT] = 99.0
    with pytest.raises(ValueError, match="unknown damper model code 99"):
        b.set_spec(1, bad)
    bad[kernel.N_PLANT] = registry.CODES["dahl"]
    with pytest.raises(ValueError, match="damper model 'dahl' is not the config's 'bouc_wen'"):
        b.set_spec(1, bad)
    assert np.array_equal(b.W[kernel.O_SPEC:kernel.O_SPEC + kernel.SPEC_WIDTH, 1], np.zeros(kernel.SPEC_WIDTH))


def test_the_cache_guard_removes_stale_compilations(tmp_path, monkeypatch):
    for d in ("kernel", "dampers", "roads", "__pycache__", "dampers/__pycache__"):
        (tmp_path / d).mkdir()
    (tmp_path / "dampers" / "m.py").write_text("A = 1\n")
    (tmp_path / "roads" / "r.py").write_text("B = 1\n")
    (tmp_path / "kernel" / "k.py").write_text("C = 1\n")
    for f in ("_rng.py", "_pcg64.py", "_fma.py", "_atomic.py", "env.py"):
        (tmp_path / f).write_text("")
    (tmp_path / "__pycache__" / "env.f-1.py311.nbi").write_text("")
    assert _cache.check(tmp_path)  # no stamp yet: whatever is cached was built from unknown sources
    assert not list(tmp_path.rglob("*.nbi"))
    (tmp_path / "__pycache__" / "env.f-1.py311.nbi").write_text("")
    (tmp_path / "dampers" / "__pycache__" / "m.g-3.py311.1.nbc").write_text("")
    (tmp_path / "env.py").write_text("# numba watches this one itself\n")
    assert not _cache.check(tmp_path) and len(list(tmp_path.rglob("*.nb?"))) == 2
    (tmp_path / "dampers" / "m.py").write_text("A = 2\n")
    assert _cache.check(tmp_path)
    assert not list(tmp_path.rglob("*.nb?"))
    (tmp_path / "__pycache__" / "env.f-1.py311.nbi").write_text("")
    (tmp_path / "kernel" / "k.py").write_text("C = 2\n")  # the kernel's modules inline each other
    assert _cache.check(tmp_path) and not list(tmp_path.rglob("*.nb?"))
    assert (tmp_path / "__pycache__" / "inlined-sources.sha256").read_text().strip() == _cache.fingerprint(tmp_path)
    # a cache under NUMBA_CACHE_DIR, in the folder numba names after each source folder
    from numba.core import caching, config

    monkeypatch.setattr(config, "CACHE_DIR", str(tmp_path / "user-cache"))
    elsewhere = tmp_path / "user-cache" / caching._CacheLocator.get_suitable_cache_subpath(
        str(tmp_path / "dampers" / "m.py"))
    elsewhere.mkdir(parents=True)
    (elsewhere / "m.g-3.py311.nbi").write_text("")
    assert not _cache.check(tmp_path) and (elsewhere / "m.g-3.py311.nbi").exists()
    (tmp_path / "roads" / "r.py").write_text("B = 2\n")
    assert _cache.check(tmp_path) and not (elsewhere / "m.g-3.py311.nbi").exists()


TOY_MODULE = '''"""A toy damper: a spring and a voltage-controlled dashpot, F = (1 + u) c ż + k x."""

from dataclasses import dataclass
from typing import ClassVar

from numba import njit

from .model import DamperModel, Packed, slots


@dataclass(frozen=True)
class ToyParams(Packed):
    c: float = 800.0
    k: float = 2000.0

    name: ClassVar[str] = "toy"
    n_states: ClassVar[int] = 0
    v_max: ClassVar[float] = 5.0


_I = slots(ToyParams)
_C, _K = _I["c"], _I["k"]


@njit(cache=True, inline="always")
def rhs(p, x, v, u, s0, s1):
    return (1.0 + u) * p[_C] * v + p[_K] * x, 0.0, 0.0


MODEL = DamperModel(ToyParams, rhs, "F = (1 + u) c ż + k x")
'''

TOY_ROAD = '''"""A toy road: a ramp r = a t."""

from numba import njit


@njit(cache=True, inline="always")
def ramp_at(R, o, t, t_seg):
    return R[o + 1] * t, R[o + 1]
'''

TOY_SCRIPT = '''
import json
import gymnasium as gym
import numpy as np
import qcar_env
from qcar_env.dampers.registry import CODES, MODELS

kw = dict(damper={"model": "toy", "c": 600.0}, road={"kind": "toy_ramp", "rate": 0.02},
          info_keys=["force", "travel", "dtravel", "voltage", "road", "droad", "t"], episode_seconds=0.5)
rng = np.random.default_rng(0)
actions = rng.uniform(-1.0, 1.0, size=(50, 1)).astype(np.float32)
out = {"code": CODES["toy"], "n_models": len(MODELS), "force_err": 0.0, "forces": 0, "road_err": 0.0}

def check(info, i=None):
    get = (lambda k: info[k]) if i is None else (lambda k: info[k][i])
    f, v, x, u = get("force"), get("dtravel"), get("travel"), get("voltage")
    out["force_err"] = max(out["force_err"], abs(f - ((1.0 + u) * 600.0 * v + 2000.0 * x)) / (abs(f) + 1e-9))
    out["forces"] += 1
    out["road_err"] = max(out["road_err"], abs(get("road") - 0.02 * get("t")), abs(get("droad") - 0.02))

env = gym.make("QuarterCarMR-v0", **kw)
obs, info = env.reset(seed=7)
check(info)
single = [obs]
for a in actions:
    obs, r, term, trunc, info = env.step(a)
    check(info)
    single.append(obs)
venv = gym.make_vec("QuarterCarMR-v0", num_envs=2, **kw)
obs, info = venv.reset(seed=[7, 8])
vec = [obs[0]]
for a in actions:
    obs, r, term, trunc, info = venv.step(np.stack([a, -a]))
    check(info, 0)
    check(info, 1)
    vec.append(obs[0])
out["single_equals_vector"] = bool(np.array_equal(np.array(single), np.array(vec)))
out["moved"] = float(np.abs(np.array(single)).max())
print("RESULT " + json.dumps(out))
'''


def test_a_damper_model_and_a_road_kind_added_through_the_registries_step_in_both_envs(tmp_path):
    """The recipes of docs/extending.md on a copy of the package: each piece's module and one line
    in its registry, nothing else; compiled from scratch (the copy has no cache)."""
    pkg = tmp_path / "qcar_env"
    shutil.copytree(Path(qcar_env.__file__).parent, pkg, ignore=shutil.ignore_patterns("__pycache__"))
    (tmp_path / "configs").symlink_to(Path(qcar_env.__file__).parent.parent / "configs")
    (pkg / "dampers" / "toy.py").write_text(TOY_MODULE)
    reg = pkg / "dampers" / "registry.py"
    text = reg.read_text()
    assert text.count("    variable.MODEL,\n") == 1
    text = text.replace("    variable.MODEL,\n", "    variable.MODEL,\n    toy.MODEL,\n")
    text = text.replace("from . import bingham,", "from . import toy\nfrom . import bingham,")
    reg.write_text(text)
    (pkg / "roads" / "toy_ramp.py").write_text(TOY_ROAD)
    reg = pkg / "roads" / "registry.py"
    text = reg.read_text()
    anchor = "                  fill=obstacles.fill_haversine, window=obstacles.active_window),\n"
    assert text.count(anchor) == 1
    line = '    RoadComponent("toy_ramp", ("rate",), toy_ramp.ramp_at, spec={"rate": 0.01}),\n'
    text = text.replace(anchor, anchor + line)
    text = text.replace("from . import iso8608, obstacles, paper", "from . import iso8608, obstacles, paper, toy_ramp")
    reg.write_text(text)
    run = subprocess.run([sys.executable, "-c", TOY_SCRIPT], cwd=tmp_path, capture_output=True, text=True,
                         timeout=900, env={**__import__("os").environ, "PYTHONPATH": str(tmp_path)})
    lines = [ln for ln in run.stdout.splitlines() if ln.startswith("RESULT ")]
    assert run.returncode == 0 and lines, run.stderr[-3000:]
    res = json.loads(lines[0][7:])
    assert res["code"] == len(registry.MODELS) and res["n_models"] == len(registry.MODELS) + 1
    assert res["forces"] == 1 + 50 + 100 and res["force_err"] < 1e-12 and res["road_err"] < 1e-15
    assert res["single_equals_vector"] and res["moved"] > 0.0
