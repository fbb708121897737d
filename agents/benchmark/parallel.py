"""Benchmark cells as Ray tasks (``qcar benchmark --workers N [--address ADDR]``).

Each missing cell is one task running :func:`~agents.benchmark.cells.cell_task` (the same
``run_cell`` as ``--workers 1``) on a copy of the suite; an oracle cell maps its per-seed solves
to tasks of their own. The driver keeps the output folder: it saves each cell as it finishes,
so an interrupted or failed run resumes from every finished cell.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Callable, Sequence

from ..distributed import blas_threads, call_with_threads, cancel, ray_map, ray_session, remote
from .cells import cell_task

if TYPE_CHECKING:
    from .suite import Suite

__all__ = ["CellFailedError", "run_cells_ray"]


class CellFailedError(RuntimeError):
    """Benchmark cells whose task raised twice (first try and retry); ``failed`` maps cell -> error."""

    def __init__(self, failed: dict[str, str]) -> None:
        self.failed = dict(failed)
        lines = "; ".join(f"{cid}: {err}" for cid, err in self.failed.items())
        super().__init__(f"{len(self.failed)} benchmark cell(s) failed after a retry: {lines} (the finished cells "
                         "are saved; run the same command again to resume)")


def _error_text(exc: BaseException) -> str:
    cause = getattr(exc, "cause", None) or exc
    return f"{type(cause).__name__}: {cause}"


def run_cells_ray(suite: Suite, cells: Sequence[tuple[int, int]], names: Sequence[str],
                  on_done: Callable[[int, tuple[list[dict[str, Any]], dict[str, Any], dict[str, Any]]], None], *,
                  workers: int | None = None, address: str | None = None) -> None:
    """Run the cells ``(row index, scenario index)`` of ``suite`` as Ray tasks; ``on_done(k, (rows,
    trace, extra))`` is called in the driver as cell k finishes, in finishing order.

    A task that raises is retried once; cells that still fail raise :class:`CellFailedError`
    naming them after the others finished. Ctrl-C cancels the running tasks and re-raises."""
    if not cells:
        return
    with ray_session(workers, address) as ray:
        suite_ref = ray.put(suite.portable())
        task = remote(call_with_threads)
        threads = blas_threads()
        # at most `workers` cells in flight (on a cluster too); an oracle cell's solves come on top
        limit = int(workers) if workers else len(cells)
        refs: dict[Any, int] = {}
        pending: list[Any] = []
        failed: dict[str, str] = {}

        def submit(k: int) -> None:
            ri, si = cells[k]
            ref = task.remote(threads, cell_task, suite_ref, ri, si, ray_map)
            refs[ref] = k
            pending.append(ref)

        queue = iter(range(len(cells)))
        try:
            for k in queue:
                submit(k)
                if len(pending) >= limit:
                    break
            while pending:
                ready, rest = ray.wait(pending, num_returns=1)
                pending[:] = rest
                for ref in ready:
                    nxt = next(queue, None)
                    if nxt is not None:
                        submit(nxt)
                    k = refs[ref]
                    try:
                        got = ray.get(ref)
                    except ray.exceptions.RayError as exc:
                        failed[names[k]] = _error_text(exc)
                        continue
                    on_done(k, got)
        except BaseException:
            # Ctrl-C (or a failing save): stop the workers; every cell saved so far stays
            cancel(pending)
            raise
        if failed:
            raise CellFailedError(failed)
