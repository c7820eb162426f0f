"""Where ``mocap batch edit``'s time goes on local workers, in wall and CPU time: a fresh
worker's start (interpreter and imports when spawned, the parent's preload when forked, kernels
loaded from the cache), the work a clip costs once warm, and a whole batch's start-up (from the call to the first row, less that row's own work)
and CPU over the parent and its workers; with what the 2-core ratio to the one-process loop
would be from that accounting. ``python -m bench.batch_startup [N_CLIPS [JOBS [CORPUS_DIR]]]`` (a
corpus folder kept between runs is made once).

The edit is ``bench.test_batch``'s (feet planted and a reach) over ``bench.corpus`` clips."""

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REACH = ("right_hand", 20, 50, (10.0, 20.0, 10.0))
OPTIONS = {"plant_feet": True, "reach": [REACH]}

WORKER = """
import json, os, sys, time
t0, c0 = time.perf_counter(), time.process_time()
import mocap.batch.job as job
from mocap.batch.job import run_job
t1, c1 = time.perf_counter(), time.process_time()
forked = hasattr(job, "forkable") and job.forkable()  # (as mocap.batch.run starts its workers)
if forked:
    job.preload("edit")
t2, c2 = time.perf_counter(), time.process_time()
read, write = os.pipe()
if forked and os.fork():
    os.close(write)
    with os.fdopen(read) as pipe:
        clips = json.load(pipe)
    os.wait()
else:
    clips = []
    for path, out in json.loads(sys.argv[1]):
        t, c = time.perf_counter(), time.process_time()
        run_job({"operation": "edit", "input": path, "outputs": [out + ".bvh", out + ".report.json"],
                 "options": json.loads(sys.argv[2]), "threads": 1})
        clips.append((time.perf_counter() - t, time.process_time() - c))
    if forked:
        os.write(write, json.dumps(clips).encode())
        os._exit(0)
print(json.dumps({"import": (t1 - t0, c1 - c0), "forked": forked, "preload": (t2 - t1, c2 - c1), "clips": clips}))
"""


def fresh_worker(paths, out, options):
    """A fresh interpreter's import of ``mocap.batch.job``, the preload of a forked pool (none
    where workers are spawned), and a worker's per-clip (wall, CPU) seconds over ``paths`` (forked
    after the preload, or in that interpreter); ``process_s``: the whole process's wall time."""
    from mocap.batch.run import _options

    t0 = time.perf_counter()
    pairs = [(str(p), str(Path(out) / p.stem)) for p in paths]
    done = subprocess.run([sys.executable, "-c", WORKER, json.dumps(pairs), json.dumps(_options("edit", options))],
                          capture_output=True, text=True, check=True)
    return {**json.loads(done.stdout), "process_s": time.perf_counter() - t0}


BATCH = """
import json, resource, sys, time
import mocap.batch.run as run

arrivals = []
record = run._record
run._record = lambda manifest, row: (arrivals.append((time.perf_counter(), row["time_s"])), record(manifest, row))
children, own = resource.getrusage(resource.RUSAGE_CHILDREN), time.process_time()
t0 = time.perf_counter()
rows = run.batch("edit", [sys.argv[1]], sys.argv[2], jobs=int(sys.argv[3]), **json.loads(sys.argv[4]))
wall = time.perf_counter() - t0
after = resource.getrusage(resource.RUSAGE_CHILDREN)
print(json.dumps({"wall_s": wall, "startup_s": arrivals[0][0] - t0 - arrivals[0][1],
                  "parent_cpu_s": time.process_time() - own,
                  "workers_cpu_s": (after.ru_utime + after.ru_stime) - (children.ru_utime + children.ru_stime),
                  "work_s": sum(r["time_s"] for r in rows), "clips": len(rows)}))
"""


def whole_batch(folder, out, jobs):
    """One ``batch`` call in a fresh interpreter, as ``mocap batch`` makes it (``mocap.batch.run``
    imported first): wall time, start-up (call to the first row's arrival less that row's work),
    and CPU time of that process from the call on and of its (reaped) workers."""
    done = subprocess.run([sys.executable, "-c", BATCH, str(folder), str(out), str(jobs), json.dumps(OPTIONS)],
                          capture_output=True, text=True, check=True)
    return json.loads(done.stdout)


def loop(paths, out):
    """The one-process loop through the batch's own job (``run_job``), warm: wall and CPU."""
    from mocap.batch.job import run_job
    from mocap.batch.run import _options

    options = _options("edit", OPTIONS)
    Path(out).mkdir()
    t0, c0 = time.perf_counter(), time.process_time()
    for p in paths:
        run_job({"operation": "edit", "input": str(p), "outputs": [f"{out}/{p.stem}.bvh", f"{out}/{p.stem}.report.json"],
                 "options": options, "threads": 1})
    return {"wall_s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0}


def main(n_clips=200, jobs=2, corpus=None):
    from bench.corpus import make_corpus
    from mocap.ops import warmup

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(corpus or Path(tmp) / "corpus")
        paths = sorted(folder.glob("*.bvh")) if corpus and folder.exists() else sorted(make_corpus(folder, n_clips, seed=0))
        warmup()
        load0 = os.getloadavg()[0]
        worker = fresh_worker(paths[:6], Path(tmp) / "fresh", OPTIONS)
        one = loop(paths, Path(tmp) / "loop")
        many = whole_batch(folder, Path(tmp) / "batch", jobs)
        load1 = os.getloadavg()[0]
    warm = sorted(c for _, c in worker["clips"][1:])[len(worker["clips"][1:]) // 2]
    first_extra = worker["clips"][0][1] - warm
    # a worker's CPU before its work is steady: a spawned one's import, or the forking parent's preload (once)
    start_cpu = (0 if worker["forked"] else worker["import"][1]) + worker["preload"][1] + first_extra
    # idle cores: the workers' start side by side, then the work and the parent's CPU shared over the jobs
    per_clip = (one["cpu_s"] + many["parent_cpu_s"]) / n_clips
    predicted = {n: start_cpu + n * per_clip / jobs for n in (n_clips, 1000)}
    print(json.dumps({"clips": n_clips, "jobs": jobs, "load_before_after": [load0, load1], "fresh_worker": worker,
                      "worker_start_cpu_s": start_cpu, "first_clip_extra_cpu_s": first_extra, "loop": one,
                      "batch": many, "ratio_measured": one["wall_s"] / many["wall_s"],
                      "ratio_from_cpu": {n: n * one["cpu_s"] / n_clips / t for n, t in predicted.items()}}, indent=1))


if __name__ == "__main__":
    main(*map(int, sys.argv[1:3]), *sys.argv[3:4])
