"""How each clip stands its feet flat: per foot, over the frames its ankle and toe joint are both
low (within ``LOW`` leg of their own 5th percentile heights) and slow (the ankle's step under its
40th percentile), the median pitch of the ankle-to-toe bone below the ground, and the ankle's and
the pelvis's heights over the clip's floor (the 2nd percentile of the lower of ankle and toe), in
legs (hip to ankle). A retarget's result stands as its target's own captures do where these
match the target's clip (issue 26: CMU's flat foot bone points 10 degrees down, Bandai's 40).

    .venv/bin/python -m bench.retarget_stance CLIP.bvh [CLIP.bvh ...]

Y-up clips; joints found by ``mocap.humanoid``'s mappings, positions by ``Motion.fk`` of the file
as written (frame 0 left out: often a reference pose)."""

import sys
import warnings

import numpy as np

import mocap
from mocap.humanoid import humanoid

LOW = 0.04  # legs over a point's own 5th percentile height: that point is down


def stance(path):
    """``{side: (flat frames, pitch degrees, ankle legs, pelvis legs)}`` of the clip at ``path``."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mocap.BVHWarning)
        motion = mocap.load(path)
    body = humanoid(motion.skeleton)
    p = motion.fk(only="positions").positions[1:]
    out = {}
    for side in ("left", "right"):
        hip, knee, ankle, toe = (p[:, body.joint(f"{side}_{r}")] for r in ("hip", "knee", "ankle", "toe"))
        leg = np.median(np.linalg.norm(hip - knee, axis=1) + np.linalg.norm(knee - ankle, axis=1))
        bone = toe - ankle
        pitch = np.degrees(np.arctan2(-bone[:, 1], np.hypot(bone[:, 0], bone[:, 2])))
        floor = np.percentile(np.minimum(ankle[:, 1], toe[:, 1]), 2)
        step = np.r_[0.0, np.linalg.norm(np.diff(ankle, axis=0), axis=1)]
        flat = ((ankle[:, 1] < np.percentile(ankle[:, 1], 5) + LOW * leg) & (toe[:, 1] < np.percentile(toe[:, 1], 5) + LOW * leg)
                & (step < np.percentile(step, 40)))
        pelvis = p[:, body.joint("pelvis"), 1]
        out[side] = (int(flat.sum()), float(np.median(pitch[flat])), float((np.median(ankle[flat, 1]) - floor) / leg),
                     float((np.median(pelvis[flat]) - floor) / leg))
    return out


def main(paths):
    print("| clip | foot | flat frames | foot bone pitch (deg) | ankle over floor (leg) | pelvis over floor (leg) |")
    print("|---|---|---|---|---|---|")
    for path in paths:
        for side, (n, pitch, ankle, pelvis) in stance(path).items():
            print(f"| {path.rsplit('/', 1)[-1]} | {side} | {n} | {pitch:.1f} | {ankle:.3f} | {pelvis:.3f} |")


if __name__ == "__main__":
    main(sys.argv[1:])
