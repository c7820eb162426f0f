"""The library at another revision, run beside this checkout: its sources exported from git (once
per session) and a function of them called in a subprocess on arrays saved to a file.

``run(rev, code, **arrays)`` execs ``code`` with ``arrays`` as numpy arrays by name (and ``np``,
``mocap``), ``mocap`` imported from that revision (its compiled kernels are cached like this
checkout's, by their sources' hash); ``code`` sets ``result``, a dict of arrays and numbers, which is
returned. For speed side by side: the same inputs timed here and there, in the same run.
``kernels_of(rev, module)`` imports one of ``rev``'s kernel modules into this process instead
(``mocap_module_of`` one of its ``mocap`` modules): its cached objects may define symbols this
checkout's also define, and the one loaded second then runs the first's (``bench.cached_symbols``
checks). ``best_of`` times calls taking turns.
"""

import importlib
import importlib.util
import subprocess
import sys
import tempfile
import time
from functools import lru_cache
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
MAIN = "eecee5f"  # main before the chains' preparation moved into the kernels (issue 25)
RELEASE_BEFORE = "8ea7463"  # the last commit before chains were solved relative to their base and scaled (issue 15)
PARSE_BEFORE = "c7d74ab"  # main before the reader's speed-ups (issue 28)
PARSE_ROWS_BEFORE = "25523ec"  # main before the 64-byte block kernel and mask line count (issue 28; cdad8d4 before that)
FK_BEFORE = "24e7e97"  # main before FK ran four frames in simd lanes (issue 28; 93d4372 before the blocked kernel)
WRITE_BEFORE = "841faa8"  # main before the writer's eight-digit fast path (issue 28)
RETARGET_BEFORE = "841faa8"  # main before the retarget speed-ups (issue 26)

_RUNNER = """
import sys, numpy as np
sys.path.insert(0, sys.argv[1])
import mocap
assert mocap.__file__.startswith(sys.argv[1]), mocap.__file__
data = dict(np.load(sys.argv[2]))
scope = dict(data, np=np, mocap=mocap)
exec(sys.argv[3], scope)
np.savez(sys.argv[2], **scope["result"])
"""


@lru_cache(maxsize=None)
def export(rev):
    """A folder holding ``rev``'s sources, ``mocap.kernels`` and ``mocap.viewer`` linked in as installed."""
    folder = Path(tempfile.mkdtemp(prefix=f"mocap-{rev}-"))
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev], capture_output=True, check=True).stdout
    subprocess.run(["tar", "-x", "-C", str(folder)], input=archive, check=True)
    for name in ("kernels", "viewer"):
        (folder / "mocap" / name).symlink_to(folder / name)
    return str(folder)


def run(rev, code, **arrays):
    """``result`` of ``code`` run on ``arrays`` with ``rev``'s mocap (see the module); ``rev`` None: this checkout's."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "data.npz"
        np.savez(path, **arrays)
        root = str(ROOT) if rev is None else export(rev)
        subprocess.run([sys.executable, "-c", _RUNNER, root, str(path), code], check=True, cwd=tmp)
        with np.load(path) as out:
            return {k: out[k] for k in out.files}



def best_of_turns(revs, code, turns, **arrays):
    """``{(who, key): value}``: ``code`` run (``run``) with each of ``revs`` (``{who: rev}``, ``None``
    for this checkout) in turn, ``turns`` times; a number its least over the turns (a time), a uint8
    array (a digest) its bytes, which must be the same in every turn."""
    best = {}
    for _ in range(int(turns)):
        for who, rev in revs.items():
            for key, value in run(rev, code, **arrays).items():
                if value.dtype == np.uint8:
                    assert best.setdefault((who, key), value.tobytes()) == value.tobytes(), f"{who}: {key} changed between turns"
                else:
                    best[who, key] = min(best.get((who, key), np.inf), float(value))
    return best

def kernels_of(rev, module):
    """``rev``'s ``kernels.MODULE`` imported into this process (as the package ``kernels_REV``)."""
    folder = Path(tempfile.mkdtemp(prefix=f"mocap-kernels-{rev}-"))
    (folder / f"kernels_{rev}").symlink_to(Path(export(rev)) / "kernels")
    sys.path.insert(0, str(folder))
    return importlib.import_module(f"kernels_{rev}.{module}")


def mocap_module_of(rev, name):
    """``rev``'s ``mocap.NAME`` run as a module of its own (``mocap_NAME_REV``), its imports of the rest
    of ``mocap`` this checkout's: for a module whose neighbours' interfaces are the same at ``rev``."""
    path = Path(export(rev)) / "mocap" / f"{name.replace('.', '/')}.py"
    spec = importlib.util.spec_from_file_location(f"mocap_{name}_{rev}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def best_of(calls, rounds, clock=time.perf_counter):
    """``{name: seconds}``: the best of ``rounds`` runs of each of ``calls`` (``{name: function}``),
    taking turns, so that a shared machine's drift falls on all alike; ``clock``: wall
    (``time.perf_counter``) or CPU time (``time.process_time``)."""
    best = dict.fromkeys(calls, float("inf"))
    for _ in range(rounds):
        for name, call in calls.items():
            t0 = clock()
            call()
            best[name] = min(best[name], clock() - t0)
    return best


def rate_rows(name, size, calls, rounds):
    """Print the Markdown rows ``| name | MB | threads | clock | before | here | here / before |``
    of ``calls`` (``{"before": f, "here": f}``, each handling ``size`` bytes) on 1 thread (wall and
    CPU time) and 2 (wall): MB/s, best of ``rounds`` taking turns (5 x ``rounds`` under 10 MB)."""
    import numba

    for n_threads, clock in ((1, "wall"), (1, "cpu"), (2, "wall")):
        numba.set_num_threads(n_threads)
        best = best_of(calls, rounds if size > 10e6 else 5 * rounds, time.perf_counter if clock == "wall" else time.process_time)
        rate = {who: size / s / 1e6 for who, s in best.items()}
        print(f"| {name} | {size / 1e6:.1f} | {n_threads} | {clock} | {rate['before']:.0f} | {rate['here']:.0f} "
              f"| {rate['here'] / rate['before']:.2f} |", flush=True)
