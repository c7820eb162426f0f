"""A round trip A -> B -> A joint by joint (issue 26): for every joint of A (End Sites aside), by
name, the worst and median angle between its world orientations before and after, and its worst
distance over the body's height, by FK of the written files (``tests.motion_measures``); the
joints B has by name are marked. Joints past 0.5 degrees or 0.3 % are listed.

    .venv/bin/python bench/retarget_round_trip_joints.py A.bvh B.bvh [--no-plant-feet]
"""

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent), str(HERE.parent / "tests")]

import tests.motion_measures as mm  # noqa: E402
from conftest import load_quiet  # noqa: E402
from mocap.retarget import retarget  # noqa: E402
from retarget_round_trips import written  # noqa: E402


def main(a_path, b_path, plant=True):
    a, b = load_quiet(a_path), load_quiet(b_path)
    back = written(retarget(written(retarget(a, b, plant_feet=plant)[0]), a, plant_feet=plant)[0])
    (p0, _, w0), (p1, _, w1) = mm.fk_full(a), mm.fk_full(back)
    up = mm.up_axis(p0[1:], a.skeleton.names)[0]
    height = np.median(p0[1:, :, up].max(1) - p0[1:, :, up].min(1))
    print(f"{Path(a_path).name} via {Path(b_path).name}, feet {'planted' if plant else 'free'}\n")
    print("| joint | in B | orientation worst (deg) | median | position worst (% height) |\n|---|---|---|---|---|")
    for j, name in enumerate(a.skeleton.names):
        if a.skeleton.end_site[j]:
            continue
        turn = mm.turn_angle(w0[:, j], w1[:, j])
        moved = 100 * np.linalg.norm(p0[:, j] - p1[:, j], axis=-1) / height
        if turn.max() > 0.5 or moved.max() > 0.3:
            print(f"| {name} | {'yes' if name in b.skeleton.names else ''} | {turn.max():.2f} | {np.median(turn):.2f} | {moved.max():.2f} |")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], "--no-plant-feet" not in sys.argv)
