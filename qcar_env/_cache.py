"""Keeps numba's on-disk cache of the package true to its sources.

numba checks the stamp of a compiled function's own file only, while the kernel inlines the
damper models, the road kinds and the generator helpers from other files (and their registries
decide which code it compiles). So those files are fingerprinted at import; when the fingerprint
differs from the one the cache was built with, the package's cached compilations are removed and
compile again on first use.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
#: the sources other files' compiled code inlines (and the overload helper the dispatch compiles with)
INLINED = ("kernel", "dampers", "roads", "_rng.py", "_pcg64.py", "_fma.py", "_atomic.py", "_overload.py")
_STAMP = "inlined-sources.sha256"


def fingerprint(root: Path = PACKAGE) -> str:
    """sha256 over the inlined sources (paths and contents)."""
    h = hashlib.sha256()
    for entry in INLINED:
        p = root / entry
        for f in sorted(p.rglob("*.py")) if p.is_dir() else [p] if p.is_file() else []:
            h.update(f.relative_to(root).as_posix().encode())
            h.update(f.read_bytes())
    return h.hexdigest()


def _cache_dirs(root: Path) -> list[Path]:
    """Where numba keeps the cache of the sources under ``root``: next to them (``__pycache__``),
    or under ``NUMBA_CACHE_DIR`` or the user's cache folder, in a folder per source folder named
    as numba names it."""
    from numba.core import caching, config
    from numba.misc.appdirs import AppDirs

    source_dirs = sorted({f.parent for f in root.rglob("*.py")})
    dirs = [d / "__pycache__" for d in source_dirs]
    bases = [Path(config.CACHE_DIR)] if config.CACHE_DIR else []
    bases.append(Path(AppDirs(appname="numba", appauthor=False).user_cache_dir))
    for base in bases:
        dirs += [base / caching._CacheLocator.get_suitable_cache_subpath(str(d / "_.py")) for d in source_dirs]
    return [d for d in dirs if d.is_dir()]


def check(root: Path = PACKAGE) -> bool:
    """Remove the cached compilations under ``root`` if its inlined sources changed since they
    were made; returns whether it did. Errors (a read-only install) leave the cache as it is."""
    try:
        stamp_dir = root / "__pycache__"
        stamp = stamp_dir / _STAMP
        now = fingerprint(root)
        if stamp.is_file() and stamp.read_text().strip() == now:
            return False
        for d in _cache_dirs(root):
            for f in list(d.glob("*.nbi")) + list(d.glob("*.nbc")):
                f.unlink(missing_ok=True)
        stamp_dir.mkdir(exist_ok=True)
        tmp = stamp.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(now + "\n")
        os.replace(tmp, stamp)
        return True
    except OSError:
        return False
