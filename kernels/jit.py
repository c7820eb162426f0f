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

Compiled code is cached in a folder named after a hash of this package's sources
(``$NUMBA_CACHE_DIR`` or ``~/.cache``, then ``fabrik-mocap/kernels-<hash>``): numba keys its cache
on each function's own file only, so a kernel that inlines a helper from another file would
otherwise keep stale code after that file changes.

Every jitted function keeps its plain Python body as ``.py_func``; the tests run both and compare.
Set ``NUMBA_DISABLE_JIT=1`` to run the whole package un-jitted.
"""

import hashlib
import os
from pathlib import Path

import numba

FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}


def _cache_dir():
    sources = sorted(Path(__file__).parent.glob("*.py"))
    digest = hashlib.sha256(b"".join(p.read_bytes() for p in sources)).hexdigest()[:16]
    root = os.environ.get("NUMBA_CACHE_DIR") or os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return str(Path(root) / "fabrik-mocap" / f"kernels-{digest}")


numba.config.CACHE_DIR = _cache_dir()


def kernel(fn=None, *, parallel=False):
    """Decorate a kernel (or helper) with the package policy."""
    deco = numba.njit(cache=True, nogil=True, fastmath=FASTMATH, parallel=parallel, error_model="numpy")
    return deco if fn is None else deco(fn)


def exact_kernel(fn=None, *, parallel=False):
    """Like :func:`kernel` but IEEE-exact (no fast-math)."""
    deco = numba.njit(cache=True, nogil=True, fastmath=False, parallel=parallel, error_model="numpy")
    return deco if fn is None else deco(fn)


prange = numba.prange
