"""Numba settings shared by every kernel of the package, and the key that keeps its cache fresh.

``FASTMATH``: reassociation, FMA contraction, no signed zeros, reciprocal approximation; no
``nnan``/``ninf``, so that a NaN state stays visible. ``LANES``: quadrature points are padded to
a multiple of 8 (zero weight) so that point loops map onto whole AVX-512 vectors of doubles.

**Cache key.** numba's on-disk cache (``cache=True``) stamps a compiled function with the
contents of its *own* source file only: a kernel in ``kernels/elastic3d.py`` that inlines a law
of ``materials/neo_hookean.py`` would be loaded stale after an edit of ``neo_hookean.py`` alone.
Importing this module therefore installs a :class:`PackageCacheLocator` (:data:`LOCATOR`) in
front of numba's locators: every cached function defined in this package keeps numba's cache
location but is stamped with :func:`source_stamp`, the SHA-256 of the contents of *all* the
package's numba modules (every ``.py`` file that imports numba). An edit of any of them invalidates every cached
kernel of the package, which then compiles afresh (numba overwrites the stale entries in place;
nothing accumulates). Every numba module of the package imports this one first (a test checks
it), so the locator is in place before their decorators run. A user-set
``NUMBA_CACHE_LOCATOR_CLASSES`` replaces numba's locator list, this one included.
"""

from __future__ import annotations

import functools
import hashlib
import re
from pathlib import Path

from numba.core import caching

__all__ = ["FASTMATH", "LANES", "PACKAGE_DIR", "LOCATOR", "numba_modules", "source_stamp",
           "install", "PackageCacheLocator"]

FASTMATH = {"nsz", "arcp", "contract", "reassoc"}
"""fastmath flags of the hot kernels (no nnan/ninf: NaN states stay visible). A set, as numba
requires; never modify it."""

LANES = 8
"""Quadrature points are padded to a multiple of this (zero weight): whole SIMD vectors."""

PACKAGE_DIR = Path(__file__).resolve().parent

_IMPORTS_NUMBA = re.compile(r"^\s*(from\s+numba[\s.]|import\s+numba\b)", re.MULTILINE)


def numba_modules(root: Path = PACKAGE_DIR) -> list[Path]:
    """The ``.py`` files under ``root`` that import numba, sorted (the stamped sources)."""
    return sorted(p for p in Path(root).rglob("*.py")
                  if _IMPORTS_NUMBA.search(p.read_text(encoding="utf-8")))


def source_stamp(root: Path = PACKAGE_DIR) -> str:
    """SHA-256 over the relative paths and contents of :func:`numba_modules` of ``root``."""
    root = Path(root)
    h = hashlib.sha256()
    for p in numba_modules(root):
        h.update(p.relative_to(root).as_posix().encode())
        h.update(b"\0")
        h.update(p.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


class PackageCacheLocator(caching._CacheLocator):
    """numba cache locator for the functions defined under :attr:`root`: the location numba's
    own locators choose, the freshness stamp :func:`source_stamp` of the whole of ``root``."""

    root: Path = PACKAGE_DIR

    def __init__(self, inner):
        self._inner = inner

    @classmethod
    def from_function(cls, py_func, py_file):
        try:
            Path(py_file).resolve().relative_to(cls.root)
        except (ValueError, OSError):
            return None                         # not ours: the next locators decide
        for base in caching.CacheImpl._locator_classes:
            if issubclass(base, PackageCacheLocator):
                continue
            inner = base.from_function(py_func, py_file)
            if inner is not None:
                return cls(inner)
        return None

    def ensure_cache_path(self):
        self._inner.ensure_cache_path()

    def get_cache_path(self):
        return self._inner.get_cache_path()

    def get_source_stamp(self):
        return _stamp(self.root)

    def get_disambiguator(self):
        return self._inner.get_disambiguator()


@functools.lru_cache(maxsize=None)
def _stamp(root: Path) -> str:
    return source_stamp(root)


def install(root: Path) -> type:
    """Stamp every numba-cached function defined under ``root`` with :func:`source_stamp`
    (``root``): puts a :class:`PackageCacheLocator` for it first in numba's locator list.
    Call before the decorators of the package's modules run. Returns the locator class."""
    root = Path(root).resolve()
    for cls in caching.CacheImpl._locator_classes:
        if isinstance(cls, type) and issubclass(cls, PackageCacheLocator) and cls.root == root:
            return cls
    cls = type(f"PackageCacheLocator_{root.name}", (PackageCacheLocator,), {"root": root})
    caching.CacheImpl._locator_classes.insert(0, cls)
    return cls


LOCATOR = install(PACKAGE_DIR)
"""The locator of this package's cached kernels."""
