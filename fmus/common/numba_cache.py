"""Where numba caches a crane package's compiled kernels: one folder per package content, shared by copies.

numba caches each compiled function next to its source (``__pycache__``) and checks only that function's
own file. Two things follow for an FMU, which every host unpacks into a folder of its own (the master's FMU
cache, fmpy's, libcosim's and ecos' temporary folders, each edition of one FMU): each new folder compiles
every kernel again (about 20 s for the crane), and a kernel that calls a function of another module (a shared
geometry formula, a parameter index) keeps its cached machine code after that other module changed.

So each crane package calls :func:`set_up_numba_cache` first thing in its ``__init__``. It registers with
numba a cache locator for the package's files whose folder is named by a hash of all of the package's
sources (the shared modules linked into it included): ``<root>/numba/<package>-<hash>``
(``package_cache.py``, which also keeps the start-up solvers' solutions). Every copy of the same package
content then shares one compiled cache, and a changed source gets a new, empty folder. The locator uses
numba's cache machinery (``numba.core.caching``: its CacheImpl's locator list; the source stamps must be
content hashes, as they are in numba 0.68, so that copies in other folders agree); where it cannot be
registered or the folder cannot be written, numba caches next to the sources as before, and then the
package's in-tree cache is removed whenever any of its sources changed.
"""

from __future__ import annotations

import os
from pathlib import Path

from .package_cache import package_cache_folder, sources_digest


def set_up_numba_cache(package_folder: Path) -> None:
    """Share the compiled kernels of the package in ``package_folder`` by its content (see the module)."""
    if not _register_locator(package_folder, package_cache_folder(package_folder, "numba")):
        _refresh_in_tree_cache(package_folder, sources_digest(package_folder))


def _register_locator(package_folder: Path, shared: Path) -> bool:
    """Put a locator for the files of ``package_folder`` first in numba's list; False if numba has none."""
    try:
        from numba.core import caching

        base = (caching._SourceFileBackedLocatorMixin, caching._CacheLocator)
        locators = caching.CacheImpl._locator_classes
        caching._hash_source_file  # noqa: B018 - content-hash source stamps (numba 0.68): copies agree
    except (ImportError, AttributeError):
        return False
    prefix = os.path.realpath(package_folder) + os.sep
    if any(getattr(locator, "package_prefix", None) == prefix for locator in locators):
        return True  # this process registered the same folder before

    class PackageContentLocator(*base):
        """numba's cache of the files of one package folder in the folder of that package's content."""

        package_prefix = prefix

        def __init__(self, py_func, py_file) -> None:
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno

        def get_cache_path(self) -> str:
            return str(shared)

        @classmethod
        def from_function(cls, py_func, py_file):
            # the folder the file is in, not where a linked file points to (the rigid boom's package links
            # modules of the mechanics' and must cache them under its own content)
            if os.path.realpath(os.path.dirname(os.path.abspath(py_file))) + os.sep != prefix:
                return None
            return super().from_function(py_func, py_file)  # None if the folder cannot be written

    locators.insert(0, PackageContentLocator)
    return True


def _refresh_in_tree_cache(package_folder: Path, digest: str) -> None:
    """Delete the numba cache files beside the package's sources if a source changed since they were made."""
    stamp = package_folder / "__pycache__" / "numba-sources.sha256"
    try:
        if stamp.is_file() and stamp.read_text() == digest:
            return
        for cached in [*package_folder.glob("__pycache__/*.nbi"), *package_folder.glob("__pycache__/*.nbc")]:
            cached.unlink()
        stamp.parent.mkdir(exist_ok=True)
        stamp.write_text(digest)
    except OSError:  # a read-only installation: numba then compiles in memory
        pass
