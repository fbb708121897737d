"""Tests for the compile notice (qcar_env._notice) and ``qcar warmup``."""

from __future__ import annotations

import io
import re
import time
from types import SimpleNamespace

import pytest
from numba.core import event

import qcar_env  # noqa: F401  (installs the compile listener)
from qcar_env import _notice
from agents.cli import main as cli_main
from agents.warmup import groups


def test_notice_on_a_slow_call_once():
    buf = io.StringIO()
    notice = _notice.Notice("compiling", delay=0.1, stream=buf)
    assert notice.call(time.sleep, 0.5) is None
    notice.call(time.sleep, 0.5)
    assert buf.getvalue() == "compiling\n"


def test_no_notice_on_a_fast_call():
    buf = io.StringIO()
    notice = _notice.Notice("compiling", delay=0.3, stream=buf)
    assert notice.call(lambda x: x + 1, 1) == 2
    time.sleep(0.5)  # past the delay: the timer was cancelled
    assert buf.getvalue() == "" and not notice.shown


def _events(listener, module, seconds):
    data = {"dispatcher": SimpleNamespace(py_func=SimpleNamespace(__module__=module))}
    listener.notify(event.Event("numba:compile", event.EventStatus.START, data=data))
    listener.notify(event.Event("numba:compile", event.EventStatus.START, data={}))  # a nested compilation
    time.sleep(seconds)
    listener.notify(event.Event("numba:compile", event.EventStatus.END, data={}))
    listener.notify(event.Event("numba:compile", event.EventStatus.END, data=data))


@pytest.mark.parametrize("module, seconds, shown", [("qcar_env.kernel.steppers", 0.4, True),
                                                    ("qcar_env.kernel.steppers", 0.0, False),
                                                    ("other_package.mod", 0.4, False)])
def test_compile_listener(module, seconds, shown):
    buf = io.StringIO()
    listener = _notice.CompileListener(_notice.Notice("compiling", delay=0.1, stream=buf))
    _events(listener, module, seconds)
    time.sleep(0.2)
    assert listener.depth == 0
    assert (buf.getvalue() == "compiling\n") == shown


def test_the_listener_is_installed_and_sees_real_compilations(monkeypatch):
    from numba import njit

    buf = io.StringIO()
    monkeypatch.setattr(_notice.COMPILE_NOTICE, "stream", buf)
    monkeypatch.setattr(_notice.COMPILE_NOTICE, "delay", 0.0)
    monkeypatch.setattr(_notice.COMPILE_NOTICE, "shown", False)

    def add_one(x):
        return x + 1

    add_one.__module__ = "qcar_env.fake_for_the_test"
    f = njit(add_one)
    assert f(1) == 2  # compiled now: a qcar_env function, so the (immediate) notice shows
    time.sleep(0.2)
    assert buf.getvalue() == _notice.NOTICE + "\n"
    _notice.COMPILE_NOTICE.shown = False
    assert f(2) == 3  # compiled already: no event
    time.sleep(0.2)
    assert buf.getvalue() == _notice.NOTICE + "\n"


def test_qcar_warmup_reports_each_group(capsys):
    assert cli_main(["warmup", "--ids", "QuarterCarMR-v0"]) == 0
    out = capsys.readouterr().out
    timed = re.findall(r"^  (QuarterCarMR-v0: [a-zA-Z0-9 ]+?)\s+(\d+\.\d) s$", out, re.M)
    assert [g for g, _ in timed] == ["QuarterCarMR-v0: env", "QuarterCarMR-v0: vector env",
                                      "QuarterCarMR-v0: SB3 adapter"]
    total = float(re.search(r"^qcar warmup: done in (\d+\.\d) s$", out, re.M).group(1))
    assert total >= sum(float(s) for _, s in timed) - 0.2
    with pytest.raises(ValueError, match="unknown env id.*QuarterCarMR-v0"):
        groups(["NoSuchEnv-v0"])
    assert cli_main(["warmup", "--ids", "NoSuchEnv-v0"]) == 2
    assert "unknown env id" in capsys.readouterr().err


def test_warmup_all_covers_every_damper_variant_and_the_parallel_step():
    """--all's groups (not run here): every kernel specialisation of the damper registry, the
    parallel vector env per id, the road scenarios."""
    from qcar_env import ENV_IDS
    from qcar_env.batch import damper_row
    from qcar_env.dampers import make_damper
    from qcar_env.dampers.core import VARIANTS, variant
    from agents.warmup import damper_specs

    labels = [label for label, _ in groups(everything=True)]
    assert all(f"{i}: parallel vector env" in labels for i in ENV_IDS)
    assert "road scenarios" in labels and "benchmark suite default" in labels
    covered = {variant(damper_row(make_damper(spec))) for _, spec in damper_specs()}
    assert covered == set(VARIANTS)
    assert [label for label, _ in groups(["QuarterCarMR-v0"])] == [
        "QuarterCarMR-v0: env", "QuarterCarMR-v0: vector env", "QuarterCarMR-v0: SB3 adapter"]
