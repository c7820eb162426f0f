"""Lay batch jobs out over workers and keep the manifest: ``batch``."""

import contextlib
import json
import multiprocessing
import os
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path

from tqdm import tqdm

from mocap.batch.inputs import INPUTS, SUFFIXES, absolute, expand, outputs
from mocap.batch.job import die_with_parent, forkable, preload, run_job, run_jobs
from mocap.files import output_target
from mocap.humanoid import shipped_mappings
from mocap.ops import OPERATIONS
from mocap.ops import options as options_of

MANIFEST = "manifest.jsonl"
PATH_OPTIONS = ("script", "to", "mesh", "map", "to_map", "settings", "skeleton")  # files (a mapping: or a shipped one's
# name; a skeleton: or humanml3d)
IN_PROCESS_BYTES = 4 << 20  # inputs this small in all run in this process (unless jobs is given): workers cost more
GROUP_BYTES = 1 << 20  # local workers take inputs in groups of about this much (~0.2 s of edit), one task each


def batch(operation, inputs, out_dir, *, jobs=None, scheduler=None, resume=False, overwrite=False, fail_fast=False,
          progress=False, **options):
    """Run ``operation`` (one of ``mocap.ops.OPERATIONS``: info, fk, convert, edit, retarget,
    render, trim, resample, mirror, root-motion, ...) over ``inputs`` (files, folders, globs: paths
    or strings, or one of them; .bvh, or .npy for from-positions) into ``out_dir``; ``options``: the operation's (``mocap.ops``: its keyword
    options, named as the command line's flags: ``plant_feet=True``, ``script="s.toml"``,
    ``scale={...}``), defaults as there.
    Returns the manifest rows, one per input, in input order (``mocap.batch.job.run_job``; an
    input the manifest has done, its outputs all there, is not run again: status ``"skipped"``
    with ``resume``, ``"exists"`` without).

    jobs: local worker processes, 1 or more (default one per core, and a batch under 4 MB in this
    process); they end with this process, even when it is killed.
    scheduler: a Dask scheduler's address: run on that cluster instead (workers must see the same
    files). resume: also run inputs whose outputs exist but that the manifest has not done
    (replacing them). overwrite: run every input again, replacing its outputs (else an input
    with an output the manifest does not account for fails, unless resumed).
    fail_fast: stop at the first failure (inputs not run are left out of the rows).
    progress: a progress bar on stderr.
    """
    if jobs is not None and jobs < 1:
        raise ValueError(f"jobs must be 1 or more, found {jobs}")
    options = _options(operation, options)
    with _workers(jobs if not scheduler and jobs and jobs > 1 else 0, operation) as pool:  # (started while the inputs are listed)
        return _batch(operation, inputs, out_dir, jobs, scheduler, resume, overwrite, fail_fast, progress, options, pool)


def _batch(operation, inputs, out_dir, jobs, scheduler, resume, overwrite, fail_fast, progress, options, pool):
    """``batch`` with its options checked, on ``pool`` (local workers already started, or None)."""
    out = Path(absolute(out_dir))
    names = [inputs] if isinstance(inputs, (str, os.PathLike)) else inputs
    pairs = expand([os.fspath(name) for name in names], out, INPUTS.get(operation, ".bvh"))  # (bad inputs refused first)
    out.mkdir(parents=True, exist_ok=True)
    output_target(out / MANIFEST)
    done = set() if overwrite else _done(out / MANIFEST)
    rows, todo = {}, []
    for path, rel in pairs:
        outs = [str(p) for p in outputs(operation, out, rel)]
        job = {"operation": operation, "input": path, "outputs": outs, "options": options, "threads": None}
        if path in done and all(os.path.exists(p) for p in outs):
            rows[path] = {"input": path, "outputs": outs, "status": "skipped" if resume else "exists", "error": None}
        elif not (overwrite or resume) and any(os.path.exists(p) for p in outs):
            rows[path] = {"input": path, "outputs": outs, "status": "failed", "n_frames": None, "time_s": 0.0,
                          "error": f"{next(p for p in outs if os.path.exists(p))} exists (--overwrite replaces it; "
                                   "--resume skips what the manifest has done)"}
        else:
            todo.append(job)
    todo.sort(key=lambda j: -os.path.getsize(j["input"]))  # the largest first, so the workers finish together
    start, frames = time.perf_counter(), 0
    with _appending(out / MANIFEST) as manifest, tqdm(total=len(todo), unit="clip", disable=not progress) as bar:
        for row in (r for r in rows.values() if r["status"] == "failed"):
            _record(manifest, row)
        for row in _run(todo, jobs, scheduler, fail_fast, pool):
            rows[row["input"]] = row
            _record(manifest, row)
            frames += row.get("n_frames") or 0
            bar.set_postfix_str(f"{frames / max(time.perf_counter() - start, 1e-9):,.0f} frames/s", refresh=False)
            bar.update(1)
    return [rows[p] for p, _ in pairs if p in rows]


def _options(operation, given):
    """The operation's options: its defaults (``mocap.ops.options``), updated with ``given``; the
    output never onto an input (a batch has no ``force``)."""
    if operation not in SUFFIXES:
        raise ValueError(f"batch runs {', '.join(SUFFIXES)}, not {operation!r}")
    defaults = options_of(OPERATIONS[operation])
    known = set(defaults) - {"force"}
    unknown = set(given) - known
    if unknown:
        raise TypeError(f"batch {operation} has no option {', '.join(sorted(unknown))} (it has {', '.join(sorted(known))})")
    options = {**defaults, **given}
    if "force" in options:
        options["force"] = None  # (refused without naming --force, which a batch has not)
    for name in PATH_OPTIONS:  # (a worker may run elsewhere: the paths it is given are absolute)
        value = options.get(name)
        named = value in shipped_mappings() if name.endswith("map") else name == "skeleton" and value == "humanml3d"
        if value is not None and not named:
            options[name] = absolute(value)
    return options


def _done(path):
    """Inputs whose last row in the manifest ``path`` is ``ok`` or ``unmet``."""
    last = {}
    if path.exists():
        with open(path) as f:
            for line in f:
                try:
                    row = json.loads(line)
                except ValueError:  # a line cut off by a kill
                    continue
                last[row["input"]] = row["status"]
    return {name for name, status in last.items() if status in ("ok", "unmet")}


def _appending(path):
    """The manifest at ``path`` opened to append rows; a last line cut short (a crash, a full
    disk) is ended first, so that it stays a line of its own (ignored) and the next row whole."""
    manifest = open(path, "a+b")
    if manifest.seek(0, os.SEEK_END):
        manifest.seek(-1, os.SEEK_END)
        if manifest.read(1) != b"\n":
            manifest.write(b"\n")
    return manifest


def _record(manifest, row):
    """Append ``row`` to the manifest as one line, on disk before the next."""
    manifest.write(json.dumps({**row, "at": time.strftime("%Y-%m-%dT%H:%M:%S%z")}).encode() + b"\n")
    manifest.flush()
    os.fsync(manifest.fileno())


def _run(todo, jobs, scheduler, fail_fast, pool):
    """The rows of ``todo``'s jobs as they finish: on the cluster at ``scheduler``, on ``pool``,
    in this process (one worker, or a batch under ``IN_PROCESS_BYTES`` with ``jobs`` not given),
    or on local workers started now."""
    if scheduler:
        yield from _on_cluster(todo, scheduler, fail_fast)
        return
    if not todo:  # (all done already: workers started for nothing)
        return
    n = min(jobs or os.cpu_count() or 1, len(todo))
    sizes = [os.path.getsize(j["input"]) for j in todo]
    if pool is None and (n <= 1 or (jobs is None and sum(sizes) < IN_PROCESS_BYTES)):
        for job in todo:
            row = run_job(job)
            yield row
            if fail_fast and row["status"] == "failed":
                return
        return
    with _workers(n, todo[0]["operation"]) if pool is None else contextlib.nullcontext(pool) as pool:
        pending = {pool.submit(run_jobs, [{**job, "threads": 1} for job in group], fail_fast): group
                   for group in _grouped(todo, sizes, n)}
        while pending:
            finished, _ = wait(pending, return_when=FIRST_COMPLETED)
            for future in finished:
                for row in _rows_of(future, pending.pop(future)):
                    yield row
                    if fail_fast and row["status"] == "failed":
                        for f in pending:
                            f.cancel()
                        return


def _workers(n, operation):
    """A context holding ``n`` local worker processes for ``operation``'s jobs, started now (each
    ending with this process), or None for 0: forked from this process once it has imported
    what the jobs use (``preload``) where that is safe (``forkable``), else spawned."""
    if not n:
        return contextlib.nullcontext()
    fork = forkable()
    if fork:
        preload(operation)
    pool = ProcessPoolExecutor(n, mp_context=multiprocessing.get_context("fork" if fork else "spawn"),
                               initializer=die_with_parent, initargs=(os.getpid(),))
    for _ in range(n):  # (a pool starts a process a task submitted, up to n)
        pool.submit(int)
    return pool


def _grouped(todo, sizes, n):
    """``todo`` (the largest first, ``sizes`` their bytes) in groups of consecutive jobs, one a
    task for ``n`` workers: each of at least ``GROUP_BYTES`` of input, or a quarter of a worker's
    share where that is less, so small clips go together and the workers still finish together."""
    least = min(GROUP_BYTES, sum(sizes) / (4 * n))
    groups, group, size = [], [], 0
    for job, bytes_ in zip(todo, sizes):
        group.append(job)
        size += bytes_
        if size >= least:
            groups.append(group)
            group, size = [], 0
    return groups + [group] if group else groups


def _on_cluster(todo, address, fail_fast):
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise RuntimeError("--scheduler needs Dask (pip install 'fabrik-mocap[distributed]')") from None
    with Client(address) as client:
        futures = {client.submit(run_job, {**job, "threads": 1}, pure=False, key=f"mocap-{i}-{Path(job['input']).stem}"): job
                   for i, job in enumerate(todo)}
        for future in as_completed(futures):
            row = _row_of(future, futures[future])
            yield row
            if fail_fast and row["status"] == "failed":
                client.cancel(list(futures))
                return


def _row_of(future, job):
    """The row a finished future returned, or a failed row if its worker died."""
    return _rows_of(future, [job], one=True)


def _rows_of(future, jobs, one=False):
    """The rows a finished future returned (its one row with ``one``), or a failed row for each
    of ``jobs`` if its worker died."""
    try:
        return future.result()
    except Exception as e:  # the worker process was killed or crashed: its inputs failed, the others go on
        rows = [{"input": job["input"], "outputs": job["outputs"], "status": "failed", "n_frames": None, "time_s": None,
                 "error": f"the worker failed: {type(e).__name__}: {e}"} for job in jobs]
        return rows[0] if one else rows
