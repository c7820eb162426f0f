"""One batch job: an operation on one input, run in this process by the library's operation
(``mocap.ops``), the one the one-file command runs, returning the manifest row. A bad input is a
row, never an exception."""

import ctypes
import importlib
import os
import signal
import socket
import sys
import threading
import time
import warnings

import numba

from mocap.messages import one_line
from mocap.ops import OPERATIONS

ERRORS = (OSError, ValueError, KeyError, RuntimeError, MemoryError)
PR_SET_PDEATHSIG = 1  # (linux/prctl.h)
PRELOADS = {"edit": ("mocap.edit",), "retarget": ("mocap.retarget",)}  # what their first job imports (scipy.optimize: the rare held carry only)


def preload(operation):
    """Import the modules ``operation``'s jobs use (``PRELOADS``) and fill numba's typing and
    target registries: most of what a fresh worker's first job pays (about 0.75 s of CPU for an
    edit), done once in the process the workers are forked from. Starts no thread."""
    from numba.core.registry import cpu_target

    for name in PRELOADS.get(operation, ()):
        importlib.import_module(name)
    cpu_target.typing_context.refresh()
    cpu_target.target_context.refresh()


def forkable():
    """Whether workers may be forked from this process: Linux, no Python thread but this one and
    numba's thread pool not started (its threads would not follow into a fork; numpy's BLAS pool
    handles a fork itself)."""
    from numba.np.ufunc import parallel

    return (sys.platform.startswith("linux") and threading.active_count() == 1
            and not getattr(parallel, "_is_initialized", True))


def die_with_parent(parent):
    """Make this worker process end when its parent, the batch (pid ``parent``), does, killed
    or not: the kernel's parent-death signal on Linux, else a thread watching for a new parent."""
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    else:
        threading.Thread(target=_exit_when_orphaned, args=(parent,), daemon=True).start()
    if os.getppid() != parent:  # it ended before that was set
        os._exit(1)


def _exit_when_orphaned(parent):
    """Exit once this process's parent is no longer ``parent``."""
    while os.getppid() == parent:
        time.sleep(0.5)
    os._exit(1)


def run_jobs(jobs, fail_fast=False):
    """``run_job`` of each of ``jobs`` in turn: their rows, up to the first failed with ``fail_fast``."""
    rows = []
    for job in jobs:
        rows.append(run_job(job))
        if fail_fast and rows[-1]["status"] == "failed":
            break
    return rows


def run_job(job):
    """``job``: ``{"operation", "input", "outputs", "options", "threads"}`` (``threads``: numba's
    for this job, or None to leave it). Runs ``mocap.ops.OPERATIONS[operation](input, *outputs,
    **options)`` and returns the row ``{"input", "outputs", "status" ("ok", "unmet": written but
    short of what was asked, or "failed"), "error", "n_frames", "headline", "warnings", "time_s",
    "worker"}``: n_frames and headline are the ``Result``'s."""
    if job["threads"]:
        numba.set_num_threads(min(job["threads"], numba.config.NUMBA_NUM_THREADS))
    t0 = time.perf_counter()
    outputs = job["outputs"]
    row = {"input": job["input"], "outputs": outputs, "status": "ok", "error": None, "n_frames": None, "headline": {},
           "warnings": [], "time_s": None, "worker": f"{socket.gethostname()}:{os.getpid()}"}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            os.makedirs(os.path.dirname(outputs[0]) or ".", exist_ok=True)
            done = OPERATIONS[job["operation"]](job["input"], *outputs, **job["options"])
            row["status"], row["n_frames"], row["headline"] = "ok" if done.met else "unmet", done.n_frames, done.headline
        except ERRORS as e:  # (a UsageError is a ValueError)
            row["status"], row["error"] = "failed", one_line(e.args[0] if isinstance(e, KeyError) and e.args else e)
        except Exception as e:  # a bug, met on this input: the input fails, the batch goes on
            row["status"], row["error"] = "failed", one_line(f"internal error: {type(e).__name__}: {e}")
    row["warnings"] = [str(w.message)[:300] for w in caught][:20]
    row["time_s"] = time.perf_counter() - t0
    return row
