"""Retargets' twists (issue 26): per matched joint, the median over the clip of its world turn
from its nearest matched ancestor (degrees), in the written result and in the ``--to`` capture
itself, by FK of the files (``tests.motion_measures``). Both walks: the two should be near, a
joint twisted about its bone shows as a difference of 90 degrees and more.

    .venv/bin/python bench/retarget_twists.py [SOURCE TARGET]

(default: the Bandai walk and the CMU walk, both ways; needs ../shared for the Bandai clips).
"""

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent), str(HERE.parent / "tests")]

import tests.motion_measures as mm  # noqa: E402
from conftest import SHARED, load_quiet  # noqa: E402
from mocap.cli import sample_path  # noqa: E402
from mocap.humanoid import ROLES, humanoid  # noqa: E402
from mocap.retarget import retarget  # noqa: E402
from retarget_round_trips import written  # noqa: E402


def turns(source, target):
    """``[(ancestor role, role, target's own, result's)]`` median turns, degrees."""
    out = written(retarget(source, target)[0])
    body, src_body = humanoid(target.skeleton), humanoid(source.skeleton)
    roles = [r for r in ROLES if r in body.joints and r in src_body.joints]
    role_of = {body.joint(r): r for r in roles}
    w_ref, w_out = mm.fk_full(target)[2], mm.fk_full(out)[2]
    rows = []
    for r in roles:
        j = body.joint(r)
        a = int(target.skeleton.parents[j])
        while a >= 0 and a not in role_of:
            a = int(target.skeleton.parents[a])
        if a >= 0:
            rows.append((role_of[a], r) + tuple(float(np.median(mm.turn_angle(w[:, a], w[:, j]))) for w in (w_ref, w_out)))
    return rows


def main(pairs):
    for s, t in pairs:
        print(f"\n{Path(s).name} -> {Path(t).name}\n\n| joint | target's own | result |\n|---|---|---|")
        for a, r, theirs, ours in turns(load_quiet(s), load_quiet(t)):
            print(f"| {a} -> {r} | {theirs:.1f} | {ours:.1f}{' (!)' if abs(ours - theirs) > 40 else ''} |")


if __name__ == "__main__":
    walk, bandai = str(sample_path()), str(SHARED / "bandai1_walk_normal_001.bvh")
    main([tuple(sys.argv[1:3])] if len(sys.argv) == 3 else [(bandai, walk), (walk, bandai)])
