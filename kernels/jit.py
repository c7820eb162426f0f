"""The one jit policy for every kernel in this package.

- ``kernel``: cached, ``nogil``, NumPy's error model, fast-math without ``nnan``/``ninf`` (NaN checks and infinities
  keep working). Reassociation is on (the loop vectorizer needs it), so no kernel may rely on
  compensated arithmetic. Functions inline into each other only when their flags agree, so
  kernels and their helpers all use this one set.
- ``exact_kernel``: the same without fast-math, for code whose result must be correctly rounded
  (the decimal parser relies on one IEEE multiply or divide being exact).
- NumPy's error model: a float division by zero gives inf or NaN rather than raising. Kernels
  trust their inputs (``mocap`` validates them) and guard their own divisions; the check numba
  would otherwise add to every division costs a branch and a raising path in every helper (the
  limited FABRIK's projection ran about a third faster without them).
- ``parallel=True`` is given only to kernels whose outer batch loop is a ``prange``.

Compiled code is cached in a folder named after a hash of this package's sources and of the name
it is imported under (``$NUMBA_CACHE_DIR`` or ``~/.cache``, then ``fabrik-mocap/kernels-<hash>``,
``CACHE_DIR``; numba's own setting, and so every other library's cache, is left alone): numba keys
its cache on each function's own file only, so a kernel that inlines a helper from another file
would otherwise keep stale code after that file changes; and a cached kernel names the classes of
its types (``simd.Lanes``, ``fk.Layout``) by their module, which another import of the same sources
(``bench.reference.kernels_of``) could not load. The kernels' files go straight into that folder,
stamped with their contents (``_SharedLocator``; numba's own locator files them under a hash of the
source's folder and stamps them with its modification time), so every checkout of the same sources
on a machine, and every worker of a cluster sharing the folder, loads what one compiled.

Every jitted function keeps its plain Python body as ``.py_func``; the tests run both and compare.
Set ``NUMBA_DISABLE_JIT=1`` to run the whole package un-jitted.
"""

import hashlib
import os
from pathlib import Path

import numba
from numba.core import caching

FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}


HERE = Path(__file__).resolve().parent


def _cache_dir():
    sources = sorted(HERE.glob("*.py"))
    digest = hashlib.sha256(__package__.encode() + b"".join(p.read_bytes() for p in sources)).hexdigest()[:16]
    root = os.environ.get("NUMBA_CACHE_DIR") or os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return str(Path(root) / "fabrik-mocap" / f"kernels-{digest}")


CACHE_DIR = _cache_dir()


class _SharedLocator(getattr(caching, "UserProvidedCacheLocator", None) or caching._UserProvidedCacheLocator):
    """numba's cache locator for this package's files (only: other libraries' caches stay where
    numba puts them): ``CACHE_DIR`` itself, content stamps."""

    def __init__(self, py_func, py_file):
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        self._cache_path = CACHE_DIR

    def get_source_stamp(self):
        return hashlib.sha256(Path(self._py_file).read_bytes()).hexdigest()

    @classmethod
    def from_function(cls, py_func, py_file):
        if Path(py_file).resolve().parent != HERE:
            return None
        self = cls(py_func, py_file)
        try:
            self.ensure_cache_path()
        except OSError:  # no writable cache: numba's other locators are tried
            return None
        return self


(getattr(caching, "CacheImpl", None) or caching._CacheImpl)._locator_classes.insert(0, _SharedLocator)


def compiled():
    """Whether ``CACHE_DIR`` holds compiled kernels already (else the first calls compile them)."""
    return any(Path(CACHE_DIR).glob("*.nbi"))


def kernel(fn=None, *, parallel=False, inline=False):
    """Decorate a kernel (or helper) with the package policy; ``inline``: a helper numba inlines into
    its callers' code before compiling them (no call: the arrays it takes are not reference counted
    for it, and its arithmetic is compiled as if written out there)."""
    deco = numba.njit(cache=True, nogil=True, fastmath=FASTMATH, parallel=parallel, error_model="numpy",
                      inline="always" if inline else "never")
    return deco if fn is None else deco(fn)


def exact_kernel(fn=None, *, parallel=False, inline=False):
    """Like :func:`kernel` but IEEE-exact (no fast-math)."""
    deco = numba.njit(cache=True, nogil=True, fastmath=False, parallel=parallel, error_model="numpy",
                      inline="always" if inline else "never")
    return deco if fn is None else deco(fn)


prange = numba.prange
