"""``mocap batch``: folders and globs, outputs never overwritten, a corrupt file among good ones,
resume after a kill, local worker processes and a real Dask ``LocalCluster``. Outputs are judged
by reading them back, not by the manifest alone."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import mocap
from conftest import DATA, walk_batch
from mocap.batch import batch
from mocap.cli import main, sample_path


@pytest.fixture
def clips(tmp_path):
    """A folder of clips: walks/ (3 copies of the bundled walk), others/ (PyMO, cmu-max) and a
    corrupt one in others/."""
    root = tmp_path / "in"
    (root / "walks").mkdir(parents=True)
    (root / "others" / "deep").mkdir(parents=True)
    for i in range(3):
        shutil.copy(sample_path(), root / "walks" / f"walk{i}.bvh")
    shutil.copy(DATA / "pymo_av-8walk-meredith-hvha-rep1.bvh", root / "others" / "pymo.bvh")
    shutil.copy(DATA / "cmu-max_131_01_mj-start-walk-stop.bvh", root / "others" / "deep" / "cmumax.bvh")
    return root


def rows_of(out):
    with open(out / "manifest.jsonl") as f:
        return [json.loads(line) for line in f]


def test_folders_and_globs_keep_relative_paths(clips, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["batch", "convert", str(clips / "others"), str(clips / "walks" / "walk*.bvh"), "-o", str(out)]) == 0
    written = sorted(p.relative_to(out).as_posix() for p in out.rglob("*.bvh"))
    assert written == ["deep/cmumax.bvh", "pymo.bvh", "walk0.bvh", "walk1.bvh", "walk2.bvh"]
    for rel, src in [("pymo.bvh", clips / "others" / "pymo.bvh"), ("walk1.bvh", clips / "walks" / "walk1.bvh")]:
        assert np.array_equal(mocap.load(out / rel).channels, mocap.load(src).channels)
    rows = rows_of(out)
    assert len(rows) == 5 and {r["status"] for r in rows} == {"ok"} and sum(r["n_frames"] for r in rows) == sum(
        mocap.load(r["input"]).n_frames for r in rows)
    assert "5 inputs (5 ok)" in capsys.readouterr().out


def test_a_corrupt_file_is_reported_and_the_others_done(clips, tmp_path, capsys):
    (clips / "others" / "broken.bvh").write_text("HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 x\n")
    out = tmp_path / "out"
    assert main(["batch", "edit", str(clips), "-o", str(out), "--plant-feet"]) == 1
    rows = {os.path.basename(r["input"]): r for r in rows_of(out)}
    assert rows["broken.bvh"]["status"] == "failed" and "broken.bvh:4:14: expected OFFSET Z" in rows["broken.bvh"]["error"]
    done = [r for name, r in rows.items() if name != "broken.bvh"]
    assert len(done) == 5 and all(r["status"] == "ok" and r["headline"]["reached"] == 1.0 for r in done)
    edited = mocap.load(out / "walks" / "walk0.bvh")
    report = json.loads((out / "walks" / "walk0.report.json").read_text())
    assert edited.n_frames == mocap.load(sample_path()).n_frames == report["n_frames"]
    assert not (out / "others" / "broken.bvh").exists()
    assert "failed: " in capsys.readouterr().err


def test_outputs_are_never_overwritten_unless_asked(clips, tmp_path):
    out = tmp_path / "out"
    assert main(["batch", "fk", str(clips / "walks"), "-o", str(out)]) == 0
    before = {p: p.read_bytes() for p in out.glob("*.npz")}
    (out / "walk1.npz").write_bytes(b"mine")
    assert main(["batch", "fk", str(clips / "walks"), "-o", str(out)]) == 0  # a rerun: what the manifest has done stays
    assert (out / "walk1.npz").read_bytes() == b"mine" and (out / "walk0.npz").read_bytes() == before[out / "walk0.npz"]
    assert len(rows_of(out)) == 3  # (nothing run, nothing recorded)
    assert main(["batch", "fk", str(clips / "walks"), "-o", str(out), "--resume"]) == 0  # never redoes a complete one
    assert (out / "walk1.npz").read_bytes() == b"mine" and len(rows_of(out)) == 3
    (out / "manifest.jsonl").unlink()  # outputs the manifest does not account for: refused without a flag
    assert main(["batch", "fk", str(clips / "walks"), "-o", str(out)]) == 1
    assert all(r["status"] == "failed" and f"{r['outputs'][0]} exists" in r["error"] for r in rows_of(out)[-3:])
    assert main(["batch", "fk", str(clips / "walks"), "-o", str(out), "--overwrite"]) == 0
    with np.load(out / "walk1.npz") as z:
        assert np.array_equal(z["positions"], mocap.load(sample_path()).fk().positions)


def test_resume_after_a_kill_leaves_no_partial_output(tmp_path):
    """A batch killed (SIGKILL) mid-way, then resumed: every input done once more than nothing,
    no temporary or partial file anywhere, the done ones not redone."""
    out, run = walk_batch(tmp_path, 40, 1)
    proc = subprocess.Popen(run, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if (out / "manifest.jsonl").exists() and len(rows_of(out)) >= 3:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    first = {r["input"] for r in rows_of(out)}
    assert 3 <= len(first) < 40, "the batch finished before it could be killed"
    assert subprocess.run(run + ["--resume"], capture_output=True).returncode == 0
    rows = rows_of(out)
    redone = [r for r in rows[len(first):] if r["status"] != "skipped"]
    assert {r["input"] for r in redone} == {str(p) for p in (tmp_path / "in").glob("*.bvh")} - first
    assert not [p for p in out.rglob("*") if ".tmp" in p.name]
    walk = mocap.load(sample_path())
    for i in range(40):
        assert mocap.load(out / f"walk{i:02d}.bvh").n_frames == walk.n_frames
        assert json.loads((out / f"walk{i:02d}.report.json").read_text())["tasks"][0]["reached"] == 1.0


def test_local_workers_give_what_one_process_gives(clips, tmp_path):
    """Two spawned workers (this process has run kernels; numba at one thread each, small clips
    grouped per task) against the in-process run: the same files byte for byte, the same reports
    but for their timings."""
    one = batch("edit", [str(clips / "walks"), str(clips / "others")], tmp_path / "one", jobs=1, plant_feet=True)
    two = batch("edit", [str(clips / "walks"), str(clips / "others")], tmp_path / "two", jobs=2, plant_feet=True)
    assert [r["status"] for r in one] == [r["status"] for r in two] == ["ok"] * 5
    assert len({r["worker"] for r in two}) == 2
    for a, b in zip(one, two):
        assert {k: v for k, v in a["headline"].items() if k != "frames_per_s"} == {
            k: v for k, v in b["headline"].items() if k != "frames_per_s"}
    assert_same_outputs(one, tmp_path / "one", tmp_path / "two")


def assert_same_outputs(rows, one, two):
    """Each of ``rows``' BVH under ``one`` byte for byte the one under ``two``, its report the
    same but for the timings and paths."""
    untimed = ("time_s", "frames_per_s", "files")
    for row in rows:
        bvh, report = (os.path.relpath(p, one) for p in row["outputs"])
        assert (one / bvh).read_bytes() == (two / bvh).read_bytes()
        reports = [json.loads((side / report).read_text()) for side in (one, two)]
        assert [{k: v for k, v in r.items() if k not in untimed} for r in reports] == [
            {k: v for k, v in reports[0].items() if k not in untimed}] * 2


FORKED = """
import sys
from mocap.batch.job import forkable
from mocap.batch.run import batch
assert forkable()  # (a fresh process: its workers are forked after the preload)
rows = batch("edit", sys.argv[1:3], sys.argv[3], jobs=2, plant_feet=True)
assert [r["status"] for r in rows] == ["ok"] * 5 and len({r["worker"] for r in rows}) == 2
"""


def test_forked_workers_give_what_one_process_gives(clips, tmp_path):
    """A fresh process forks its workers (what the edit imports loaded once, before the fork):
    the same files byte for byte as the in-process run, the same reports but for their timings."""
    folders = [str(clips / "walks"), str(clips / "others")]
    one = batch("edit", folders, tmp_path / "one", jobs=1, plant_feet=True)
    subprocess.run([sys.executable, "-c", FORKED, *folders, str(tmp_path / "two")], check=True, timeout=300)
    assert_same_outputs(one, tmp_path / "one", tmp_path / "two")


def test_workers_are_spawned_once_threads_run(monkeypatch):
    """No fork from a process with numba's thread pool started, or with another Python thread."""
    import threading

    from numba.np.ufunc import parallel

    from mocap.batch.job import forkable

    mocap.load(sample_path()).fk()  # (parallel kernels: numba's pool started)
    assert parallel._is_initialized and not forkable()
    monkeypatch.setattr(parallel, "_is_initialized", False)
    stop = threading.Event()
    thread = threading.Thread(target=stop.wait)
    thread.start()
    try:
        assert not forkable()
    finally:
        stop.set()
        thread.join()


def test_small_clips_go_in_groups_that_keep_the_workers_even():
    """Each job once, in order; a group closes once it holds GROUP_BYTES, or a quarter of a
    worker's share where that is less."""
    from mocap.batch.run import GROUP_BYTES, _grouped

    sizes = [5 * GROUP_BYTES, 2 * GROUP_BYTES] + [GROUP_BYTES // 8] * 95
    groups = _grouped(list(range(len(sizes))), sizes, 2)
    assert [j for g in groups for j in g] == list(range(len(sizes)))
    assert [len(g) for g in groups] == [1, 1] + [8] * 11 + [7]
    few = [GROUP_BYTES // 16] * 16  # 1 MB over 2 workers: groups of an eighth of it, two clips each
    assert [len(g) for g in _grouped(list(range(16)), few, 2)] == [2] * 8


def test_a_rerun_with_nothing_left_to_do_on_workers(clips, tmp_path):
    first = batch("fk", [str(clips / "walks")], tmp_path / "out", jobs=2)
    again = batch("fk", [str(clips / "walks")], tmp_path / "out", jobs=2, resume=True)
    assert [r["status"] for r in first] == ["ok"] * 3 and [r["status"] for r in again] == ["skipped"] * 3


def test_fail_fast_on_local_workers_stops_at_a_failure(clips, tmp_path):
    (clips / "others" / "broken.bvh").write_text("HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 x\n")
    rows = batch("edit", [str(clips)], tmp_path / "out", jobs=2, fail_fast=True, plant_feet=True)
    assert [r["status"] for r in rows].count("failed") == 1 and len(rows) <= 6


def test_unknown_options_are_refused_with_the_known_ones(clips, tmp_path):
    with pytest.raises(TypeError, match="batch edit has no option plant_fet .*plant_feet"):
        batch("edit", [str(clips)], tmp_path / "out", plant_fet=True)


def test_the_dask_path_on_a_local_cluster(clips, tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        rows = batch("retarget", [str(clips / "walks")], tmp_path / "out", scheduler=cluster.scheduler_address,
                     scale=0.8)
    assert [r["status"] for r in rows] == ["ok"] * 3
    assert all(r["headline"]["leg_ratio"] == pytest.approx(0.8, rel=0.05) for r in rows)
    small = mocap.load(tmp_path / "out" / "walk2.bvh")
    assert small.n_frames == mocap.load(sample_path()).n_frames and np.isfinite(small.channels).all()
