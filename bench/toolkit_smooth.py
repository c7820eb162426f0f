"""Issue 27's smoothing figures for `bench/results/toolkit-smooth.md`, measured with the tests' own code
(`tests/test_toolkit_smooth.py`'s helpers over `tests/motion_measures`): per clip, noise of 0.5 degrees on every
rotation channel and 3 mm on the root, smoothed; the mean over frames of the largest joint error against the clean
clip (a share of the height, 2.1 legs), the jitter against the clean's, the clean clip's own change, and the worse
foot's pivot skate ratio of a clip planted by `mocap edit --plant-feet`, smoothed; the noise that passes the filter (the
noisy clip smoothed against the clean clip smoothed); 120 fps walks resampled to 30 fps for the 2.5 Hz rows; and `mocap
measure`'s figures of each clean clip; over the whole corpus, each foot's stillest point's skate (`Clip.stance_skate`: End
Sites included) over the source's contacts, smoothed against the source's. Run from the checkout:
`.venv/bin/python bench/toolkit_smooth.py` (needs ../shared)."""

import glob
import sys
import warnings

sys.path.insert(0, "tests")
import motion_measures as mm  # noqa: E402
from test_toolkit_smooth import body, error, jitter, noisy, pivot_skates  # noqa: E402

from mocap.edit import PlantFeet, edit  # noqa: E402
from mocap.edit.pose import reference_pose  # noqa: E402
from mocap.toolkit.measure import measure  # noqa: E402
from mocap.toolkit.resample import resample  # noqa: E402
from mocap.toolkit.smooth import smooth  # noqa: E402

S = "../shared/data/bvh/"
CLIPS = [("mocap/data/cmu_12_01_walk.bvh", None), (S + "cmu-max_131_01_mj-start-walk-stop.bvh", None),
         (S + "pymo_av-8walk-meredith-hvha-rep1.bvh", None), (S + "xia-cmuskel_neutral_01_walk.bvh", None),
         (S + "pybvh_test3_fingers.bvh", None), (S + "assimp_boxing-toes.bvh", None),
         (S + "bandai1_walk_normal_001.bvh", 2.5), (S + "bandai2_walk_active_013.bvh", 2.5), (S + "bandai1_kick_normal_001.bvh", 2.5),
         ("mocap/data/cmu_12_01_walk.bvh", 2.5), (S + "xia-cmuskel_neutral_01_walk.bvh", 2.5), (S + "pymo_av-8walk-meredith-hvha-rep1.bvh", 2.5)]
AT_30 = 30.0  # a 120 fps clip given --cutoff 2.5 is resampled to this first (a 30 fps walk on other skeletons than Bandai's)
warnings.simplefilter("ignore")
print("| clip | fps | cutoff Hz | noisy vs clean (height) | noise through (height) | jitter / clean's | clean changed (height) | "
      "planted clip's pivot skate ratio |")
print("|---|---|---|---|---|---|---|---|")
for path, cutoff in CLIPS:
    clean = mm.load_quiet(path)
    if cutoff and round(1 / clean.frame_time) != AT_30:
        clean = resample(clean, AT_30)
    p, first, _, height, _ = body(clean)
    back = mm.fk(smooth(noisy(clean), cutoff=cutoff)[0])[0]
    kept = mm.fk(smooth(clean, cutoff=cutoff)[0])[0]
    planted = edit(clean, [PlantFeet(start=1 if reference_pose(clean) else 0)])[0]
    held = mm.fk(planted)[0]
    skate = max(after / before for before, after in pivot_skates(held, mm.fk(smooth(planted, cutoff=cutoff)[0])[0], planted))
    print(f"| {path.split('/')[-1]} | {1 / clean.frame_time:.0f} | {cutoff or 'default'} | {error(back, p, first, height):.4f} | "
          f"{error(back, kept, first, height):.4f} | "
          f"{jitter(back, first, clean.frame_time) / jitter(p, first, clean.frame_time):.2f} | {error(kept, p, first, height):.4f} | "
          f"{skate:.2f} |")
print()
print("| clip | humanml3d_skating_ratio | kimodo_skating_ratio | physdiff_skate_mm | physdiff_penetrate_mm | physdiff_float_mm | jitter m/s^3 |")
print("|---|---|---|---|---|---|---|")
for path, _ in CLIPS[:9]:
    r = measure(mm.load_quiet(path))
    print(f"| {path.split('/')[-1]} | {r['humanml3d_skating_ratio']:.3f} | {r['kimodo_skating_ratio']:.3f} | {r['physdiff_skate_mm']:.2f} | "
          f"{r['physdiff_penetrate_mm']:.2f} | {r['physdiff_float_mm']:.1f} | {r['jitter']:.0f} |")
print()
print("| clip (the corpus, default cutoff) | the stillest foot point's skate over the source's contacts, smoothed / source's: left | right |")
print("|---|---|---|")
for path in sorted(glob.glob(S + "*.bvh")):
    clip = mm.load_quiet(path)
    src = mm.Clip(clip)
    out = mm.Clip(smooth(clip)[0], ref=src)
    ratios = [out.stance_skate(side, src.stance_contacts(side)) / max(src.stance_skate(side), 1e-300) for side in ("left", "right")]
    print(f"| {path.split('/')[-1]} | {ratios[0]:.3f} | {ratios[1]:.3f} |")
