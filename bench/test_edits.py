"""Full-body editing over whole clips: both hands reaching moving targets and both feet planted
on the 31-joint CMU walk, every frame edited; cost against clip length, threads and characters."""

import numpy as np
import pytest

from bench.conftest import CHARACTERS, tiled_walk
from bench.edit_side_by_side import plant_and_reach
from mocap.edit import PlantFeet, Reach, edit
from mocap.humanoid import humanoid


def tasks(motion):
    """Feet planted; each hand follows a circle (radius 1, period 4 s) around a point 0.8 of the
    way from the shoulder to its captured wrist position, every frame."""
    body = humanoid(motion.skeleton)
    pose = motion.fk().positions
    n = motion.n_frames
    phase = 2 * np.pi * np.arange(n)[:, None] * motion.frame_time / 4.0
    circle = np.hstack([np.zeros((n, 1)), np.sin(phase), np.cos(phase)])
    out = [PlantFeet()]
    for side in ("left", "right"):
        s, w = body.joint(f"{side}_shoulder"), body.joint(f"{side}_wrist")
        out.append(Reach(f"{side}_hand", pose[:, s] + 0.8 * (pose[:, w] - pose[:, s]) + circle, 0, n, ease_in_frames=0,
                         ease_out_frames=0))
    return out


def _check(report):
    assert all(t["reached"] == 1.0 for t in report["tasks"][1:])
    assert all(f["reached"] == 1.0 for f in report["tasks"][0]["feet"].values())
    assert report["max_bone_length_change"] < 1e-9 and report["hinge_reversals"] == 0


@pytest.mark.parametrize("n_threads", [1, 2])
@pytest.mark.parametrize("n_frames", [1_000, 10_000, 100_000, 1_000_000])
def test_edit_whole_clip(benchmark, threads, n_frames, n_threads):
    if n_frames == 1_000_000 and n_threads == 1:
        pytest.skip("1M frames on 2 threads only (30 s a round)")
    motion = tiled_walk(n_frames)
    work = tasks(motion)
    threads(n_threads)
    edit(motion[:600], tasks(motion[:600]))
    _, report = benchmark.pedantic(edit, args=(motion, work), rounds=1 if n_frames >= 100_000 else 5, iterations=1)
    _check(report)
    benchmark.extra_info.update(frames=n_frames, threads=n_threads, frames_per_s=n_frames / benchmark.stats["min"])


@pytest.mark.parametrize("n_characters", CHARACTERS)
@pytest.mark.parametrize("n_threads", [1, 2])
def test_edit_characters(benchmark, threads, n_characters, n_threads):
    """Characters edited one after another (1,000 frames each): the per-call cost."""
    clips = [tiled_walk(1_000 + k % 100) for k in range(n_characters)]  # different lengths, separate arrays
    work = [tasks(c) for c in clips]
    threads(n_threads)
    edit(clips[0][:600], tasks(clips[0][:600]))

    def run():
        return [edit(c, w)[1] for c, w in zip(clips, work)]

    reports = benchmark.pedantic(run, rounds=3 if n_characters < 100 else 1, iterations=1)
    for r in reports:
        _check(r)
    frames = sum(c.n_frames for c in clips)
    benchmark.extra_info.update(characters=n_characters, frames=frames, threads=n_threads, frames_per_s=frames / benchmark.stats["min"])


def _real_clips():
    from pathlib import Path

    from mocap.cli import sample_path

    shared = Path(__file__).resolve().parents[2] / "shared" / "data" / "bvh"
    names = ["cmu-max_131_01_mj-start-walk-stop", "pymo_av-8walk-meredith-hvha-rep1", "assimp_boxing-toes", "xia-cmuskel_neutral_01_walk",
             "bandai1_kick_normal_001"]
    return [sample_path()] + [p for p in (shared / f"{n}.bvh" for n in names) if p.exists()]


def _timed_real_clip(benchmark, threads, path, build, rounds):
    """The report of the edit of ``build(motion)``'s tasks on the real clip at ``path``, on one
    thread, timed ``rounds`` times after a warm-up."""
    import warnings

    import mocap

    with warnings.catch_warnings():  # the boxing clip's header miscounts its frames
        warnings.simplefilter("ignore")
        motion = mocap.load(path)
    work = build(motion)
    threads(1)
    edit(motion, work)
    _, report = benchmark.pedantic(edit, args=(motion, work), rounds=rounds, iterations=1)
    benchmark.extra_info.update(frames=motion.n_frames, threads=1, frames_per_s=motion.n_frames / benchmark.stats["min"])
    return report


@pytest.mark.parametrize("path", _real_clips(), ids=lambda p: p.stem.split("_")[0])
def test_edit_real_clip(benchmark, threads, path):
    """A full-body edit of a real clip at its own length (105-3,070 frames): feet planted and
    both hands on moving targets, every frame."""
    report = _timed_real_clip(benchmark, threads, path, tasks, 3)
    assert all(f["reached"] == 1.0 for f in report["tasks"][0]["feet"].values()) and report["max_bone_length_change"] < 1e-9
    # a circle may pass out of a short arm's reach: recorded
    benchmark.extra_info.update(hands_reached=min(t["reached"] for t in report["tasks"][1:]))


@pytest.mark.parametrize("path", _real_clips(), ids=lambda p: p.stem.split("_")[0])
def test_edit_plant_and_reach(benchmark, threads, path):
    """``plant_and_reach`` on a real clip at its own length, one thread: the edit issue 24's bench
    figure keeps (``bench/results/edit-natural-cost.md``)."""
    report = _timed_real_clip(benchmark, threads, path, plant_and_reach, 15)
    assert report["max_bone_length_change"] < 1e-9
