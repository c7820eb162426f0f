"""The functions two revisions' cached kernels both define under one symbol: loaded into one
process (``reference.kernels_of``), the object loaded second calls the first one's (numba's
cached objects hold their helpers as weak symbols named by module, name, the compiling process's
function counter and the argument types; the JIT resolves a name once). Where a helper's body
differs, the kernel called second runs the first's helper, and an in-process side by side times
one revision's code in both columns. Whether names meet depends on which process compiled each
cache entry, so it is checked on the caches as they are.

    .venv/bin/python -m bench.cached_symbols REV KERNEL...

KERNEL: a cache entry's name, ``module.function`` (``fk.forward_kinematics``); REV's entries of
those are compared with every entry of this checkout's cache.
"""

import hashlib
import struct
import subprocess
import sys
import tempfile
from pathlib import Path

from bench import reference


def cache_of(rev):
    """The kernel cache folder of ``rev``'s ``kernels/`` (``kernels.jit``'s name for it), None: this checkout's."""
    from mocap.kernels import jit  # (here: a bench may have put another revision's mocap first on the path)

    folder = reference.ROOT / "kernels" if rev is None else Path(reference.export(rev)) / "kernels"
    digest = hashlib.sha256(b"".join(p.read_bytes() for p in sorted(folder.glob("*.py")))).hexdigest()[:16]
    return Path(jit.CACHE_DIR).parent / f"kernels-{digest}"


def defined(nbc):
    """The function symbols (global and weak, numba's runtime's left out) defined by the ELF objects in a ``.nbc`` file."""
    data, names, at = nbc.read_bytes(), set(), 0
    while (at := data.find(b"\x7fELF", at)) >= 0:
        (sections,), (entry, count) = struct.unpack_from("<Q", data, at + 0x28), struct.unpack_from("<HH", data, at + 0x3A)
        obj = data[at:at + sections + entry * count]
        with tempfile.NamedTemporaryFile(suffix=".o") as f:
            f.write(obj)
            f.flush()
            listing = subprocess.run(["nm", "--defined-only", f.name], capture_output=True, text=True, check=True).stdout
        names |= {p[-1] for p in map(str.split, listing.splitlines()) if p[-2] in "TW" and not p[-1].startswith("NRT")}
        at += len(obj)
    return names


def entries(cache, pattern="*"):
    """Every symbol defined by the cache entries of this Python matching ``pattern``."""
    tag = f"py{sys.version_info.major}{sys.version_info.minor}"
    return set().union(set(), *(defined(f) for f in cache.rglob(f"{pattern}-*.{tag}.*nbc")))


def shared(rev, kernels, against=None):
    """Sorted symbols that ``rev``'s cache entries of ``kernels`` and the whole cache of revision
    ``against`` (None: this checkout) both define."""
    theirs = set().union(set(), *(entries(cache_of(rev), k) for k in kernels))
    return sorted(theirs & entries(cache_of(against)))


def distinct(rev, kernels, against=None):
    """Raise unless ``rev``'s ``kernels`` (cached: call them once first) share no symbol with ``against``'s (see ``shared``)."""
    both = shared(rev, kernels, against)
    if both:
        raise SystemExit(f"{rev}'s {', '.join(kernels)} and {against or 'this checkout'}'s cached kernels define {len(both)} symbols "
                         f"alike ({both[0][:80]}...): in one process one would run the other's; run each in its own")


if __name__ == "__main__":
    found = shared(sys.argv[1], sys.argv[2:])
    print(f"{len(found)} symbols defined by {sys.argv[1]}'s {', '.join(sys.argv[2:])} and this checkout's cache alike")
    for name in found:
        print(" ", name[:120])
