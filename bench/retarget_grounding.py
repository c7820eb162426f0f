"""Issue 26's grounding and file-size figures for `bench/results/retarget-grounding.md`, measured with
`tests/motion_measures` (its own FK of the written files): per pair, each foot's distance (of the
target's leg) between its median lowest point in the source's contacts and the target capture's own in its
contacts, both found as a viewer sees them (``Clip.stance_contacts``: a foot point still and low for that
foot's own stance; signed: + the result stands higher), each foot's pivot skate against the source's (the worse foot): as before
(``foot_measures``: ankle and toe joint, each clip's own contacts against the floor of its ankles and toes),
and as a viewer sees the contacts (``Clip.stance_skate``: the stillest point of the foot, End Sites included),
over each clip's own ``stance_contacts`` and over the source's, how many frames the target capture's own contacts hold, and the bytes per
channel value against the source's own rewrite. Run from the checkout:
`.venv/bin/python bench/retarget_grounding.py` (needs ../shared for the Bandai clips)."""

import os
import sys
import tempfile

import numpy as np

import mocap
from mocap.retarget import retarget

sys.path.insert(0, "tests")
import motion_measures as mm  # noqa: E402

S = "../shared/data/bvh/"
CMU_MAX = S + "cmu-max_131_01_mj-start-walk-stop.bvh"
PAIRS = [(S + "bandai1_walk_normal_001.bvh", "mocap/data/cmu_12_01_walk.bvh"),
         (S + "bandai2_walk_active_013.bvh", "mocap/data/cmu_12_01_walk.bvh"),
         ("mocap/data/cmu_12_01_walk.bvh", S + "bandai1_walk_normal_001.bvh"),
         ("mocap/data/cmu_12_01_walk.bvh", "tests/data/pymo_av-8walk-meredith-hvha-rep1.bvh"),
         ("tests/data/pymo_av-8walk-meredith-hvha-rep1.bvh", "mocap/data/cmu_12_01_walk.bvh"),
         (S + "bandai1_walk_normal_001.bvh", CMU_MAX), (S + "bandai2_walk_active_013.bvh", CMU_MAX),
         ("mocap/data/cmu_12_01_walk.bvh", CMU_MAX), ("tests/data/pymo_av-8walk-meredith-hvha-rep1.bvh", CMU_MAX),
         (CMU_MAX, "tests/data/pymo_av-8walk-meredith-hvha-rep1.bvh"), (CMU_MAX, S + "bandai1_walk_normal_001.bvh")]


def pivot_skate(motion):
    """``{side: pivot skate, leg lengths per second}`` of a clip (``foot_measures``, frames past a T-pose, the floor of its ankles and toes)."""
    pos = mm.fk_full(motion)[0]
    t = mm.humanoid_table(motion.skeleton.names)
    frames = slice(1, None) if mm.is_tpose_frame0(motion, pos) else slice(None)
    up = mm.up_axis(pos[frames], motion.skeleton.names, t)
    leg = np.mean([mm.leg_length(pos[frames], t[s]["hip"], t[s]["knee"], t[s]["ankle"]) for s in ("left", "right")])
    floor = mm.floor_height(pos[frames][:, [t[s][r] for s in ("left", "right") for r in ("ankle", "toe")]], up)
    return {s: mm.foot_measures(pos[frames, t[s]["ankle"]], pos[frames, t[s]["toe"]], motion.frame_time, leg, up, floor)["pivot_skate_leg"]
            for s in ("left", "right")}


print("| source -> target (`--to`) | soles off (leg), left / right | pivot skate / source's: old, own contacts, "
      "source's contacts | target capture's contact frames, left / right | bytes per value |")
print("|---|---|---|---|---|")
for s, t in PAIRS:
    src, ref = mm.load_quiet(s), mm.load_quiet(t)
    out = retarget(src, ref)[0]
    with tempfile.TemporaryDirectory() as d:
        mocap.save(out, d + "/o.bvh")
        mocap.save(src, d + "/s.bvh")
        w = mm.load_quiet(d + "/o.bvh")
        per = (os.path.getsize(d + "/o.bvh") / out.channels.size) / (os.path.getsize(d + "/s.bvh") / src.channels.size)
    own, R = mm.Clip(src), mm.Clip(ref)
    W = mm.Clip(w, ref=R)
    off = [(W.contact_level(f, own.stance_contacts(f)) - R.contact_level(f)) / R.leg for f in ("left", "right")]
    before, after = pivot_skate(src), pivot_skate(w)
    own_contacts = max(W.stance_skate(f) / own.stance_skate(f) for f in ("left", "right"))
    source_contacts = max(W.stance_skate(f, own.stance_contacts(f)) / own.stance_skate(f) for f in ("left", "right"))
    held = [int(R.stance_contacts(f).sum()) for f in ("left", "right")]
    print(f"| {os.path.basename(s)[:-4][:26]} -> {os.path.basename(t)[:-4][:26]} | {off[0]:+.4f} / {off[1]:+.4f} | "
          f"{max(after[f] / before[f] for f in before):.3f}, {own_contacts:.3f}, {source_contacts:.3f} | "
          f"{held[0]} / {held[1]} of {R.motion.n_frames} | {per:.2f} |")
