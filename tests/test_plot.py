"""``qcar plot``: a benchmark folder's figures drawn again from its stored cells (identical to the
run's own), a ``qcar train`` run's learning curves, and the errors for other folders."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from agents import benchmark as bm
from agents.benchmark.stored import load_benchmark
from agents.cli import main as cli_main
from agents.report import json_strict
from agents.train import load_hyperparams, train

ENV_ID = "QuarterCarMRAuto-v0"
PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    """A 256-step PPO run with 0.5 s episodes: evaluations and finished training episodes."""
    tmp = tmp_path_factory.mktemp("run")
    hp = {**load_hyperparams("ppo", ENV_ID), "n_steps": 32, "batch_size": 64, "n_epochs": 1}
    hp["env_kwargs"] = {**hp["env_kwargs"], "episode_seconds": 0.5}
    (tmp / "ppo.yaml").write_text(yaml.safe_dump({ENV_ID: hp}))
    return train("ppo", ENV_ID, timesteps=256, n_envs=4, out=tmp / "ppo_run", config=tmp / "ppo.yaml",
                 progress_bar=False, eval_freq=128, checkpoint_freq=10_000)


@pytest.fixture(scope="module")
def bench(tmp_path_factory, run_dir) -> Path:
    """A tiny benchmark on the auto setting with a trained-run row; its figures written by the run."""
    suite = bm.load_suite({"name": "tiny_plot", "env": {"config": "auto", "episode_seconds": 1.0}, "gains": "auto",
                           "seeds": 2, "scenarios": {"iso_C": {"kind": "iso8608", "class": "C", "speed": 20.0},
                                                     "step": {"road": {"kind": "step", "t0": 0.2, "height": 0.02}}},
                           "agents": ["passive", "fixed_5v@bingham", "clipped_optimal", f"run:{run_dir}"]})
    out = tmp_path_factory.mktemp("bench") / "out"
    bm.run_benchmark(suite, out, progress=False, figures=True, echo=None)
    return out


def _pngs(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.glob("*.png"))}


def test_benchmark_figures_come_back_identical(bench, tmp_path, capsys):
    first = _pngs(bench)
    assert {"fig_iso_C.png", "fig_step.png", "improvement.png", "hysteresis_auto_mr.png",
            "hysteresis_bingham.png"} <= set(first)
    for p in bench.glob("*.png"):
        p.unlink()
    assert cli_main(["plot", str(bench)]) == 0
    printed = capsys.readouterr().out
    again = _pngs(bench)
    # the same inputs rebuilt from the files: the same pixels, byte for byte
    assert again == first
    assert all(f"wrote {bench / name}" in printed for name in first)
    assert not list(bench.glob(".*.tmp"))
    # --out elsewhere leaves the folder alone
    assert cli_main(["plot", str(bench), "--out", str(tmp_path / "figs")]) == 0
    assert _pngs(tmp_path / "figs") == first


def test_stored_benchmark_matches_the_run(bench):
    stored = load_benchmark(bench)
    data = json.loads((bench / "results.json").read_text())
    assert stored.same_config and stored.config_hash == data["config_hash"]
    assert json_strict(stored.summary) == data["summary"]
    assert len(stored.rows) == 2 * 4 * 2
    assert list(stored.traces["step"]) == ["passive@passive", "fixed_5v@bingham", "clipped_optimal@auto_mr",
                                           "run:ppo_run@auto_mr"]
    assert stored.traces["iso_C"]["passive@passive"]["z_s"].size > 50


def test_a_missing_cell_is_named(bench, tmp_path):
    import shutil

    broken = tmp_path / "broken"
    shutil.copytree(bench, broken)
    (broken / "cells" / "clipped_optimal-auto_mr__step.json").unlink()
    with pytest.raises(ValueError, match=r"lacks the cell 'clipped_optimal@auto_mr__step'"):
        load_benchmark(broken)


def test_run_folder_gives_learning_curves(run_dir, tmp_path, capsys):
    out = tmp_path / "curves"
    assert cli_main(["plot", str(run_dir), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    for name in ("learning_curves.png", "training_curves.png"):
        data = (out / name).read_bytes()
        assert data.startswith(PNG) and len(data) > 10_000, name
        assert f"wrote {out / name}" in printed
    from agents.plot import tensorboard_scalars

    steps, values = tensorboard_scalars(run_dir)
    # logged per rollout once an episode has finished: the 2nd of 2 (4 envs x 32 steps, 50-step episodes)
    assert list(steps) == [256] and np.all(np.isfinite(values)) and np.all(values < 0)
    ev = np.load(run_dir / "eval" / "evaluations.npz")
    assert list(ev["timesteps"]) == [128, 256]
    # default: into the run folder itself
    assert cli_main(["plot", str(run_dir)]) == 0
    assert (run_dir / "learning_curves.png").read_bytes().startswith(PNG)


def test_bad_folders_raise_naming_the_path(tmp_path, run_dir, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    assert cli_main(["plot", str(empty)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("qcar plot: error:") and str(empty) in err
    assert "benchmark output folder" in err and "run folder" in err
    assert cli_main(["plot", str(tmp_path / "nowhere")]) == 2
    assert "does not exist" in capsys.readouterr().err
    # a run folder without curves: no evaluations, no TensorBoard logs
    bare = tmp_path / "bare"
    bare.mkdir()
    (bare / "metadata.json").write_text((run_dir / "metadata.json").read_text())
    assert cli_main(["plot", str(bare)]) == 2
    assert "no learning curve" in capsys.readouterr().err
    # several runs need --out
    assert cli_main(["plot", str(run_dir), str(run_dir)]) == 2
    assert "give --out" in capsys.readouterr().err
    # a benchmark folder whose results.json is not one
    fake = tmp_path / "fake"
    (fake / "cells").mkdir(parents=True)
    (fake / "results.json").write_text("{}")
    with pytest.raises(ValueError, match="fake.*config"):
        load_benchmark(fake)


def test_a_moved_run_row_is_named(bench, run_dir, tmp_path):
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(bench, copy)
    data = json.loads((copy / "config.json").read_text())
    row = data["config"]["rows"][-1]
    row["agent"] = f"run:{tmp_path / 'moved'}"
    (copy / "config.json").write_text(json.dumps(data))
    (copy / "results.json").unlink()
    with pytest.raises(ValueError, match=r"copy'.*cannot be rebuilt.*moved.*metadata.json"):
        load_benchmark(copy)
