"""The scripts of examples/ (each run with ``--quick`` into a temporary folder, checked on what
it prints and writes) and every ``python`` snippet of README.md, each run alone in a fresh
interpreter."""

from __future__ import annotations

import math
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
PNG = b"\x89PNG\r\n\x1a\n"


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [env.get("PYTHONPATH")])])
    # one torch thread: the examples' small networks run several times faster so on a shared machine
    env.setdefault("OMP_NUM_THREADS", "1")
    env["MPLBACKEND"] = "Agg"
    return env


def _run(args: list[str], cwd: Path, timeout: float = 300) -> str:
    res = subprocess.run([sys.executable, *args], cwd=cwd, env=_env(), capture_output=True, text=True,
                         timeout=timeout)
    assert res.returncode == 0, f"{args} failed:\n{res.stdout[-3000:]}\n{res.stderr[-3000:]}"
    return res.stdout


def _example(name: str, tmp_path: Path, *extra: str) -> tuple[str, Path]:
    out = tmp_path / "out"
    # run from tmp_path, so that nothing lands in the checkout
    return _run([str(EXAMPLES / f"{name}.py"), "--quick", "--out", str(out), *extra], cwd=tmp_path), out


def _number(text: str, label: str) -> float:
    m = re.search(rf"^{re.escape(label)}:\s*([-+0-9.eE]+)", text, re.M)
    assert m, f"{label!r} not printed:\n{text[-2000:]}"
    x = float(m.group(1))
    assert math.isfinite(x), (label, x)
    return x


def _check_png(path: Path, min_bytes: int = 20_000) -> None:
    data = path.read_bytes()
    assert data.startswith(PNG) and len(data) > min_bytes, (path, len(data))
    from matplotlib.image import imread

    img = imread(path)
    assert img.shape[0] > 300 and img.shape[1] > 300 and img.std() > 0.01, (path, img.shape)


def test_every_example_has_a_docstring_and_the_options():
    scripts = sorted(EXAMPLES.glob("*.py"))
    assert {p.stem for p in scripts} == {"env_trajectory", "compare_controllers", "train_ppo", "identify_damper"}
    import ast

    for p in scripts:
        doc = ast.get_docstring(ast.parse(p.read_text()))
        assert doc and f"python examples/{p.name}" in doc and "--quick" in doc, p
        assert '"--out"' in p.read_text(), p


def test_env_trajectory(tmp_path):
    text, out = _example("env_trajectory", tmp_path)
    _check_png(out / "trajectory.png")
    assert _number(text, "steps") == 200  # 2 s at the 10 ms control step
    assert 0.1 < _number(text, "rms body acceleration [m/s^2]") < 20
    assert 0.0 < _number(text, "mean voltage [V]") < 5.0  # an on-off law: both levels used
    assert _number(text, "return") < 0


def test_compare_controllers(tmp_path):
    text, out = _example("compare_controllers", tmp_path)
    _check_png(out / "compare_controllers.png")
    rows = {m.group(1): [float(x) for x in m.group(2, 3, 4)]
            for m in re.finditer(r"^(\w+)\s+([0-9.]+)\s+([0-9.]+)\s+([0-9.]+)\s+\(", text, re.M)}
    assert set(rows) == {"passive", "skyhook_continuous", "clipped_optimal"}, text
    assert all(math.isfinite(v) and v > 0 for r in rows.values() for v in r)
    # the tuned law is more comfortable than the passive car on this road (seeded: deterministic)
    assert rows["clipped_optimal"][0] < rows["passive"][0]


def test_train_ppo_and_benchmark_the_run(tmp_path):
    text, out = _example("train_ppo", tmp_path)
    run = out / "ppo_run"
    for name in ("model.zip", "vecnormalize.pkl", "metadata.json"):
        assert (run / name).stat().st_size > 0
    assert _number(text, "final validation return") < 0
    _check_png(out / "learning_curves.png")
    _check_png(out / "training_curves.png")
    # the run folder loads as a policy and acts within the voltage range
    import numpy as np

    from agents.rl import SB3Agent, training_config

    agent = SB3Agent(run)
    assert agent.metadata["timesteps"] >= 4096 and agent.metadata["env_id"] == "QuarterCarMRAuto-v0"
    cfg = training_config(agent.metadata)
    agent.bind(cfg.obs_names, cfg)
    agent.reset(4)
    volts = agent.act(np.zeros((4, len(cfg.obs_names)), dtype=np.float32))
    assert volts.shape == (4,) and np.all((volts >= 0) & (volts <= 5.0))
    # its benchmark row
    import json

    data = json.loads((out / "benchmark" / "results.json").read_text())
    assert {"run:ppo_run@auto_mr", "passive@passive"} <= set(data["summary"]["iso_C"])
    for sc in ("iso_C", "bump"):
        m = re.search(rf"^run a_w on {sc}: ([0-9.]+) m/s\^2 \(([-+0-9.]+) % vs passive\)", text, re.M)
        assert m, text[-2000:]
        assert float(m.group(1)) == pytest.approx(
            data["summary"][sc]["run:ppo_run@auto_mr"]["wk_rms_body_acceleration"]["mean"], rel=1e-3)


def test_identify_damper_recovers_the_truth(tmp_path):
    text, out = _example("identify_damper", tmp_path)
    _check_png(out / "fit.png")
    assert (out / "records.csv").stat().st_size > 10_000
    errors = {m.group(1): (float(m.group(2)), float(m.group(3)), float(m.group(4)))
              for m in re.finditer(r"^(\w+)\s+([0-9.e+]+)\s+([0-9.e+]+)\s+([0-9.]+)%$", text, re.M)}
    assert set(errors) == {"gamma", "k0", "c0a", "c0b", "alpha_a", "alpha_b"}, text[-2000:]
    for name, (truth, fitted, err) in errors.items():
        assert err < 3.0 and abs(fitted - truth) / truth < 0.03, (name, truth, fitted)
    assert 0.005 < _number(text, "relative rms force error") < 0.02  # the 1 % noise


# --------------------------------------------------------------------------- README snippets
#: snippet text -> what the test runs instead, to keep it short (the README's own numbers are
#: what a reader runs): PPO's 16 384 steps -> one update of 8 x 64 steps, the oracle's 25 s time
#: limit -> 1 s, the trained agent's 1000 steps -> 200
README_SHORTER = {
    "num_envs=8, normalized_action=True))\nPPO(\"MlpPolicy\", sb3_env, verbose=1).learn(16_384":
        "num_envs=8, normalized_action=True))\nPPO(\"MlpPolicy\", sb3_env, verbose=1, n_steps=64).learn(512",
    "time_limit=25)": "time_limit=1)",
    "for _ in range(1000):": "for _ in range(200):",
}


def readme_snippets() -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", (ROOT / "README.md").read_text(), re.S | re.M)


def test_readme_snippets_are_found_and_the_substitutions_apply():
    snippets = readme_snippets()
    assert len(snippets) >= 4
    joined = "\n".join(snippets)
    for old in README_SHORTER:
        assert old in joined, f"README no longer has {old!r}: update README_SHORTER"


@pytest.mark.parametrize("i", range(len(readme_snippets())))
def test_readme_snippet_runs_alone(i, tmp_path):
    code = readme_snippets()[i]
    for old, new in README_SHORTER.items():
        code = code.replace(old, new)
    path = tmp_path / f"snippet_{i}.py"
    path.write_text(code)
    # from the checkout: snippets name files relative to it (agents/pretrained/...)
    out = _run([str(path)], cwd=ROOT, timeout=300)
    if ".learn(" in code:
        assert "total_timesteps" in out  # verbose=1: SB3's progress table
