"""Benchmark plugin of tests/test_distributed.py: ``flaky``, a 0 V row whose cell raises on its
first ``fails`` tries (each try appends a line to ``marker``), importable by the Ray workers."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from agents.controllers import FixedGains, FixedVoltage, is_registered, register_agent


class Flaky(FixedVoltage):
    """0 V; ``prepare`` raises on the first ``fails`` tries of its cell."""

    def __init__(self, marker: str, fails: int) -> None:
        super().__init__(FixedGains(0.0), name="flaky")
        self.marker, self.fails = str(marker), int(fails)

    def prepare(self, cfg: Any, seeds: Any, roads: Any, *, suite: Any = None, scenario: Any = None) -> None:
        m = Path(self.marker)
        tries = len(m.read_text().splitlines()) if m.exists() else 0
        with open(m, "a") as fh:
            fh.write("try\n")
        if tries < self.fails:
            raise RuntimeError(f"flaky: try {tries + 1} of {self.fails} failing")


if not is_registered("flaky"):
    register_agent("flaky", lambda marker="", fails=1: Flaky(marker, fails), description="test row that raises")
