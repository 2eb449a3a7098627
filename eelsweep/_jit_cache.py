"""Numba's on-disk cache, in a directory keyed by the package's sources.

Numba invalidates a cached function only when its own file changes, not when a kernel it
calls from another module does: after an edit of ``beam.py`` the cached time loop of
``integrate.py`` would still run the old element code (this happened during
development). The cache therefore lives in a directory named after a hash of every
module of the package that holds kernels (any ``njit``), so a change to any of them
starts a fresh cache, and two versions of eelsweep never share one; editing a module
without kernels keeps the cache. ``NUMBA_CACHE_DIR``, when set, is respected.
"""

from __future__ import annotations

import hashlib
import os
import pathlib

import numba


def _configure() -> None:
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    package = pathlib.Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        source = path.read_bytes()
        if b"njit" in source:
            digest.update(str(path.relative_to(package)).encode())
            digest.update(source)
    root = pathlib.Path(os.environ.get("XDG_CACHE_HOME") or pathlib.Path.home() / ".cache")
    target = root / "eelsweep" / f"numba-{digest.hexdigest()[:16]}"
    try:
        target.mkdir(parents=True, exist_ok=True)
    except OSError:  # no writable home: keep numba's default (next to the sources)
        return
    numba.config.CACHE_DIR = str(target)


_configure()
