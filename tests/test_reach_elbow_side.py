"""An eased reach whose every carry of its joint-space layer bends the elbow backwards keeps the
blend of targets where that does not (review 15 of issue 24: after the lean governor's longer
eases, the least-over carry was kept bent, the left elbow -14 degrees over 18 frames). Judged on
the written file by ``tests/motion_measures.py``'s bars: the elbow bends backwards nowhere the
source does not, and never more than 5 degrees past the source's worst."""

import pytest

import mocap
import motion_measures as mm
import natural_scenarios as ns
from conftest import SHARED, load_quiet
from mocap.edit import Reach, edit

SIDE = ("backwards", "hyperextension")


def _source(name):
    path = SHARED / f"{name}.bvh"
    if not path.exists():
        pytest.skip(f"the corpus (../shared/data/bvh) is absent: no {name}")
    return mm.Clip(load_quiet(path), name=name)


def _judged(src, tasks, tmp_path, reach):
    edited, _ = edit(src.motion, tasks)
    mocap.save(edited, tmp_path / "out.bvh")
    out = mm.Clip(load_quiet(tmp_path / "out.bvh"), ref=src)
    return mm.acceptance(src, out, reach=reach)


def test_a_short_eased_reach_out_keeps_the_elbow_on_its_side(tmp_path):
    """pymo's walk: the left hand 0.8 arm up and out, 1 s, eased in and out over 0.15 s."""
    src = _source("pymo_av-8walk-meredith-hvha-rep1")
    window = ns.window(src, 1.0)
    task = Reach("left_hand", tuple(ns.reach_goal(src, window, 0.8)), *window[:2], ease_in=0.15, ease_out=0.15)
    bars = _judged(src, [task], tmp_path, ns._given_reach(src, window, 0.15))
    assert all(bars[b]["ok"] for b in SIDE), {b: bars[b]["text"] for b in SIDE}


def test_a_far_reach_up_keeps_the_elbow_on_its_side(tmp_path):
    """deepmotion's CMU-skeleton clip: the harness's far reach (0.5 s) 1.5 arms straight up."""
    src = _source("deepmotionediting_cmuskel_example")
    sc = ns.scenario(src, "far_reach_0.5s", share=1.5, direction="up")
    bars = ns.judge(src, sc, tmp_path)["bars"]
    assert all(bars[b]["ok"] for b in SIDE), {b: bars[b]["text"] for b in SIDE}
