"""Ray for the ``qcar`` commands (docs/distributed.md): an embedded local Ray or an existing
cluster (:func:`ray_session`), and an ordered parallel ``map`` over Ray tasks (:func:`ray_map`).

Ray is an optional extra (``pip install -e ".[ray]"``); without it every command runs with
``--workers 1`` and asking for more raises :class:`RayMissingError` with the install line.
"""

from __future__ import annotations

import importlib.util
import os
from contextlib import contextmanager
from typing import Any, Callable, Iterator, Sequence

__all__ = ["INSTALL_HINT", "BLAS_TIMEOUT_VAR", "RayMissingError", "ray_available", "require_ray", "ray_session",
           "ray_map", "remote", "cancel", "check_workers", "blas_threads", "call_with_threads"]

#: OpenBLAS's spin time of idle threads, 2**n cycles (set to 4 for embedded Ray workers)
BLAS_TIMEOUT_VAR = "OPENBLAS_THREAD_TIMEOUT"
INSTALL_HINT = 'pip install -e ".[ray]"  (or: pip install "ray[tune]")'


class RayMissingError(ImportError):
    """Ray is needed (``--workers`` > 1, ``--address``, ``qcar sweep``) but not installed."""


def ray_available() -> bool:
    """Whether ``import ray`` would work."""
    return importlib.util.find_spec("ray") is not None


def require_ray(what: str = "--workers > 1") -> Any:
    """The ``ray`` module; :class:`RayMissingError` naming the install command if it is missing."""
    if not ray_available():
        raise RayMissingError(f"{what} needs Ray, which is not installed; install it with: {INSTALL_HINT}")
    import ray

    return ray


def check_workers(workers: int | None, address: str | None) -> int | None:
    """Validate ``--workers`` / ``--address``: workers >= 1 (None: 1 without an address, the
    cluster's CPUs with one); ``address`` is ``auto``, ``host:port`` or ``ray://host:port``."""
    if workers is not None and int(workers) < 1:
        raise ValueError(f"--workers must be >= 1, got {workers}")
    if address is not None:
        if not address or any(c.isspace() for c in address):
            raise ValueError(f"--address must be 'auto', 'host:port' or 'ray://host:port', got {address!r}")
    return None if workers is None else int(workers)


@contextmanager
def ray_session(workers: int | None = None, address: str | None = None) -> Iterator[Any]:
    """Yield the ``ray`` module connected to a cluster, disconnecting on exit what this call connected.

    * Ray already initialised (a test fixture, a notebook): used as it is, left running.
    * ``address`` None: an embedded local Ray with ``num_cpus=workers``, stopped on exit
      (its worker processes with it).
    * ``address`` ``auto`` / ``host:port`` / ``ray://host:port``: joins the cluster that
      ``ray start --head`` started; only this driver's connection is closed on exit.
    """
    ray = require_ray("--workers > 1 / --address")
    if ray.is_initialized():
        yield ray
        return
    if address is None:
        # the workers inherit this environment: idle OpenBLAS threads then sleep at once instead
        # of spinning, which with the driver's BLAS thread count per task oversubscribes the CPUs
        saved = os.environ.get(BLAS_TIMEOUT_VAR)
        os.environ.setdefault(BLAS_TIMEOUT_VAR, "4")
        try:
            # no dashboard (it needs ray[default] and a port); worker output would break the progress bar
            ray.init(num_cpus=int(workers or 1), include_dashboard=False, log_to_driver=False)
        finally:
            if saved is None:
                os.environ.pop(BLAS_TIMEOUT_VAR, None)
    else:
        ray.init(address=address, log_to_driver=False)
    try:
        yield ray
    finally:
        ray.shutdown()


def blas_threads() -> int | None:
    """The BLAS thread count of this process (threadpoolctl), None where no BLAS is loaded."""
    import numpy  # noqa: F401  (numpy's and scipy's BLAS)
    import scipy.linalg  # noqa: F401
    from threadpoolctl import threadpool_info

    counts = [int(i["num_threads"]) for i in threadpool_info() if i.get("user_api") == "blas"]
    return max(counts) if counts else None


def call_with_threads(threads: int | None, fn: Callable[..., Any], *args: Any) -> Any:
    """``fn(*args)`` with BLAS limited to ``threads`` threads (None: as it is).

    A BLAS reduction's rounding depends on its thread count (the oracle's solves differ in the
    last bits between 1 and 2 threads), and Ray starts its workers with one; the driver's count
    is sent with every task so that results do not depend on where a task runs."""
    if threads is None:
        return fn(*args)
    import scipy.linalg  # noqa: F401  (scipy's own BLAS: the limit covers only libraries loaded by now)
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=int(threads), user_api="blas"):
        return fn(*args)


_REMOTES: dict[tuple[Callable[..., Any], int], Any] = {}


def remote(fn: Callable[..., Any], *, retries: int = 1) -> Any:
    """``ray.remote(fn)`` with one CPU and ``retries`` retries on exceptions as well as on
    worker crashes (cached per function)."""
    ray = require_ray()
    key = (fn, retries)
    if key not in _REMOTES:
        _REMOTES[key] = ray.remote(num_cpus=1, max_retries=retries, retry_exceptions=retries > 0)(fn)
    return _REMOTES[key]


def ray_map(fn: Callable[..., Any], arglists: Sequence[Sequence[Any]]) -> list[Any]:
    """``[fn(*a) for a in arglists]`` with each call a Ray task (retried once), results in order.

    Called inside a Ray task, the caller's CPU is lent to the sub-tasks while it waits."""
    ray = require_ray()
    task = remote(call_with_threads)
    threads = blas_threads()
    refs = [task.remote(threads, fn, *a) for a in arglists]
    try:
        return ray.get(refs)
    except BaseException:
        cancel(refs)
        raise


def cancel(refs: Sequence[Any]) -> None:
    """Cancel (force-kill) the Ray tasks of ``refs`` that are still running; finished ones stay."""
    ray = require_ray()
    for r in refs:
        try:
            ray.cancel(r, force=True, recursive=True)
        except Exception:  # finished or already gone: nothing to stop
            pass
