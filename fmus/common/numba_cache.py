"""Keeping numba's on-disk cache of a package consistent with all of the package's sources.

numba caches each compiled function next to its source and checks only that function's own file: a kernel
that calls a function of another module (a shared geometry formula, a parameter index) keeps its cached
machine code after that other module changed, and silently computes with the old code. Each crane package
therefore calls :func:`refresh_numba_cache` first thing in its ``__init__``: when any ``.py`` file of the
package (the shared modules linked into it included) differs from when the cache was made, the whole cache of
the package is removed and numba compiles afresh.
"""

from __future__ import annotations

import hashlib
from pathlib import Path


def refresh_numba_cache(package_folder: Path) -> None:
    """Delete the package's numba cache files if any of its source files changed since they were made."""
    digest = hashlib.sha256()
    for source in sorted(package_folder.glob("*.py")):
        digest.update(source.name.encode())
        digest.update(source.read_bytes())
    stamp = package_folder / "__pycache__" / "numba-sources.sha256"
    try:
        if stamp.is_file() and stamp.read_text() == digest.hexdigest():
            return
        for cached in [*package_folder.glob("__pycache__/*.nbi"), *package_folder.glob("__pycache__/*.nbc")]:
            cached.unlink()
        stamp.parent.mkdir(exist_ok=True)
        stamp.write_text(digest.hexdigest())
    except OSError:  # a read-only installation: numba then compiles in memory
        pass
