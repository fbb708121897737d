"""A one-line notice on stderr while numba compiles the package's kernels.

A cold cache makes the first env or rollout spend about a minute in numba's compiler with no
word said. numba broadcasts a ``numba:compile`` event around each real compilation (a load from
its on-disk cache sends none), so a listener starts a timer when the outermost compilation of a
``qcar_env`` function begins and cancels it when that ends: a compilation still running after
``DELAY`` seconds prints :data:`NOTICE` once per process. Nothing runs per step.
"""

from __future__ import annotations

import sys
import threading
from contextlib import contextmanager
from typing import IO, Any, Callable, Iterator

from numba.core import event

__all__ = ["NOTICE", "DELAY", "Notice", "COMPILE_NOTICE", "CompileListener", "install", "silence"]

NOTICE = ("qcar: compiling the simulation kernels (first use only; a minute or a few on two cores, cached afterwards; "
          "'qcar warmup' does it ahead)")
#: seconds a compilation runs before the notice: a small helper compiles well within it
DELAY = 1.5


class Notice:
    """A message printed once (to ``stream``, default ``sys.stderr`` at the time) when a watched
    block runs longer than ``delay`` seconds."""

    def __init__(self, message: str = NOTICE, delay: float = DELAY, stream: IO[str] | None = None) -> None:
        self.message = message
        self.delay = float(delay)
        self.stream = stream
        #: whether the message was printed (or silenced): it is printed at most once
        self.shown = False
        self._lock = threading.Lock()

    def show(self) -> None:
        """Print the message unless it was printed before."""
        with self._lock:
            if self.shown:
                return
            self.shown = True
        print(self.message, file=self.stream or sys.stderr, flush=True)

    def start(self) -> threading.Timer | None:
        """A started daemon timer that shows the message after ``delay`` (None once shown)."""
        if self.shown:
            return None
        timer = threading.Timer(self.delay, self.show)
        timer.daemon = True  # never keeps the interpreter alive
        timer.start()
        return timer

    @contextmanager
    def watch(self) -> Iterator[None]:
        """Show the message if the block is still running after ``delay`` seconds."""
        timer = self.start()
        try:
            yield
        finally:
            if timer is not None:
                timer.cancel()

    def call(self, fn: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
        """``fn(*args, **kwargs)`` watched (:meth:`watch`)."""
        with self.watch():
            return fn(*args, **kwargs)


#: the package's compile notice
COMPILE_NOTICE = Notice()


class CompileListener(event.Listener):
    """Watches the outermost ``numba:compile`` event of a function of ``package`` with ``notice``
    (the compilations it triggers are nested in it)."""

    def __init__(self, notice: Notice = COMPILE_NOTICE, package: str = "qcar_env") -> None:
        self.notice = notice
        self.package = package
        self.depth = 0
        self._timer: threading.Timer | None = None

    def _ours(self, ev: event.Event) -> bool:
        data = ev.data if isinstance(ev.data, dict) else {}
        module = getattr(getattr(data.get("dispatcher"), "py_func", None), "__module__", "") or ""
        return module == self.package or module.startswith(self.package + ".")

    def on_start(self, ev: event.Event) -> None:
        if self.depth == 0 and not self._ours(ev):
            return
        self.depth += 1
        if self.depth == 1:
            self._timer = self.notice.start()

    def on_end(self, ev: event.Event) -> None:
        if self.depth == 0:
            return
        self.depth -= 1
        if self.depth == 0 and self._timer is not None:
            self._timer.cancel()
            self._timer = None


_LISTENER: list[CompileListener] = []


def install() -> None:
    """Register the package's compile listener with numba (once)."""
    if not _LISTENER:
        _LISTENER.append(CompileListener())
        event.register("numba:compile", _LISTENER[0])


def silence() -> None:
    """No compile notice in this process (for a command that says it compiles itself)."""
    COMPILE_NOTICE.shown = True
