"""``mocap smooth`` (issue 27), measured with the tests' own code (``motion_measures``): a clip with
0.5 degrees of noise on every rotation channel and 3 mm on the root comes back within 1 % of the
height of the clean clip with jitter within 1.5x the clean's; the clean clip changes by at most
0.5 % of the height; a planted clip stays planted (pivot skate at most 1.5x). "The height" is
2.1 leg lengths (hip to ankle); a figure within X % of it the mean over frames of the largest
joint error."""

import numpy as np
import pytest

import motion_measures as mm
from conftest import SHARED, cli, load_quiet
from mocap.cli import sample_path
from mocap.edit import PlantFeet, edit
from mocap.toolkit.smooth import smooth

NOISE_DEG, NOISE_M = 0.5, 0.003


def body(motion):
    """``(positions (F, J, 3), first frame of motion, leg, height, table)`` by the tests' own code."""
    p = mm.fk(motion)[0]
    t = mm.humanoid_table(list(motion.skeleton.names))
    first = 1 if mm.is_tpose_frame0(motion, p) else 0
    leg = mm.leg_length(p, t["left"]["hip"], t["left"]["knee"], t["left"]["ankle"], skip_first=bool(first))
    return p, first, leg, 2.1 * leg, t


def noisy(motion, seed=0):
    """``motion`` with Gaussian noise of ``NOISE_DEG`` on every rotation channel and ``NOISE_M`` on
    the root's position channels (a body 1.7 m tall), frame 0 kept where it is a reference pose."""
    _, first, _, height, _ = body(motion)
    sk, rng = motion.skeleton, np.random.default_rng(seed)
    c = motion.channels.copy()
    rot, root = sk.rot_cols[sk.rot_cols >= 0], sk.pos_cols[0][sk.pos_cols[0] >= 0]
    c[first:, rot] += rng.normal(0.0, NOISE_DEG, (len(c) - first, rot.size))
    c[first:, root] += rng.normal(0.0, NOISE_M * height / 1.7, (len(c) - first, root.size))
    return motion.with_channels(c)


def error(a, b, first, height):
    """Mean over frames of the largest joint distance, a share of ``height``."""
    return float(np.linalg.norm(a[first:] - b[first:], axis=-1).max(axis=1).mean() / height)


def jitter(p, first, frame_time):
    """Mean length of the joints' third differences per second cubed (file units)."""
    q = p[first:]
    return float(np.linalg.norm(q[3:] - 3 * q[2:-1] + 3 * q[1:-2] - q[:-3], axis=-1).mean() / frame_time**3)


def pivot_skates(source, out, motion):
    """Per foot: the source's pivot skate and ``out``'s over the source's contacts (leg/s)."""
    _, first, leg, _, t = body(motion)
    up = mm.up_axis(source, list(motion.skeleton.names), t)
    result = []
    for side in ("left", "right"):
        a, toe = t[side]["ankle"], t[side]["toe"]
        floor = mm.floor_height(source[first:, [a, toe]], up)
        down = (mm.contacts(source[first:, a], motion.frame_time, leg, up, floor)
                | mm.contacts(source[first:, toe], motion.frame_time, leg, up, floor))
        result.append([mm.foot_measures(p[first:, a], p[first:, toe], motion.frame_time, leg, up, floor, down)["pivot_skate_leg"]
                       for p in (source, out)])
    return result


def corpus(name):
    path = SHARED / name
    if not path.exists():
        pytest.skip(f"{path} is absent (the shared corpus)")
    return load_quiet(path)


AT_120 = ["cmu-max_131_01_mj-start-walk-stop.bvh", "pymo_av-8walk-meredith-hvha-rep1.bvh", "xia-cmuskel_neutral_01_walk.bvh",
          "pybvh_test3_fingers.bvh", "assimp_boxing-toes.bvh"]  # CMU, PyMO (inches), Xia, Z-up, and 100 fps


@pytest.mark.parametrize("name", ["bundled walk"] + AT_120)
def test_noise_goes_and_the_clean_clip_stays_at_the_default_cutoff(name):
    clean = load_quiet(sample_path()) if name == "bundled walk" else corpus(name)
    p, first, _, height, _ = body(clean)
    assert 1 / clean.frame_time >= 100
    back = mm.fk(smooth(noisy(clean))[0])[0]
    assert error(back, p, first, height) <= 0.01
    assert jitter(back, first, clean.frame_time) <= 1.5 * jitter(p, first, clean.frame_time)
    assert error(mm.fk(smooth(clean)[0])[0], p, first, height) <= 0.005


@pytest.mark.parametrize("name", ["bandai1_walk_normal_001.bvh", "bandai2_walk_active_013.bvh"])
def test_at_30_fps_a_cutoff_of_2_5_takes_the_jitter_out(name):
    clean = corpus(name)
    p, first, _, height, _ = body(clean)
    back = mm.fk(smooth(noisy(clean), cutoff=2.5)[0])[0]
    assert jitter(back, first, clean.frame_time) <= 1.5 * jitter(p, first, clean.frame_time)
    assert error(back, p, first, height) <= 0.025  # measured 0.013 and 0.022: see the next test


@pytest.mark.xfail(strict=True, reason="1.3 % of the height (issue 27's 1 %): a 2.5 Hz low-pass takes 0.8 % out of the clean walk itself "
                                       "(its hips' bob), and the noise under 2.5 Hz, which no 2.5 Hz low-pass takes out, moves it by 1.1 % "
                                       "on its own (bench/results/toolkit-smooth.md)")
def test_at_30_fps_with_a_cutoff_of_2_5_the_noisy_clip_comes_back_within_1_percent():
    clean = corpus("bandai1_walk_normal_001.bvh")
    p, first, _, height, _ = body(clean)
    assert error(mm.fk(smooth(noisy(clean), cutoff=2.5)[0])[0], p, first, height) <= 0.01


def test_a_planted_clip_stays_planted_and_a_sliding_one_slides_as_before(walk):
    planted, _ = edit(walk, [PlantFeet(start=1)])
    for clip in (planted, walk):
        source = mm.fk(clip)[0]
        out, report = smooth(clip)
        for before, after in pivot_skates(source, mm.fk(out)[0], clip):
            assert after <= 1.5 * before, (before, after)
        assert set(report["feet"]) == {"left_ankle", "right_ankle"}
    assert any(f["planted"] for f in smooth(planted)[1]["feet"].values())  # the filter carried landings into its contacts
    assert not any(f["planted"] for f in smooth(walk)[1]["feet"].values())  # the capture slides as much as before


def test_rotations_are_filtered_on_the_sphere_not_as_euler_angles(walk):
    """A joint turning steadily through the +-180 degree wrap of its Euler angle, every 1.5 s,
    comes out as it turns, within the smoothing of the capture's own jitter (a filter of the
    angles would smear each 360 degree jump over a tenth of a second)."""
    c = walk.channels.copy()
    j = walk.skeleton.index("Head")
    c[1:, walk.skeleton.rot_cols[j, 0]] = (np.arange(1, walk.n_frames) * 2.0 + 180.0) % 360.0 - 180.0  # 240 deg/s about one axis
    turning = walk.with_channels(c)
    out, _ = smooth(turning)
    before, after = mm.fk(turning)[1][1:, j], mm.fk(out)[1][1:, j]
    angle = 2 * np.degrees(np.arccos(np.clip(np.abs(np.sum(before * after, axis=-1)), 0.0, 1.0)))
    assert np.median(angle) < 0.2 and angle.max() < 2.0, angle.max()


def test_one_euro_is_an_option_and_its_kernel_runs_as_its_python(walk):
    from mocap.kernels.filters import one_euro

    rng = np.random.default_rng(1)
    x = np.cumsum(rng.normal(size=(300, 3)), axis=0)
    out, ref = np.empty_like(x), np.empty_like(x)
    one_euro(out, x, 0.01, 2.0, 0.5, 1.0)
    one_euro.py_func(ref, x, 0.01, 2.0, 0.5, 1.0)
    assert np.allclose(out, ref, rtol=0, atol=1e-9)
    p, first, _, height, _ = body(walk)
    back, report = smooth(noisy(walk), method="one-euro")
    assert report["method"] == "one-euro"
    q = mm.fk(back)[0]
    assert jitter(q, first, walk.frame_time) < 0.5 * jitter(mm.fk(noisy(walk))[0], first, walk.frame_time)  # (first order: a 4x cut)


@pytest.mark.parametrize("cutoff", [0.01, 0.001])
def test_a_cutoff_slower_than_the_clip_keeps_the_body_where_it_went(walk, cutoff):
    """A cutoff whose period outlasts the clip (100 s and more on the 4.4 s walk): the filter
    started from the clip's first frame at rest and the walk's travel became its lag, the hips
    68 units (4 m) off the way the walk went. Filtered about the line through its ends, the
    path keeps to where the walk went (its pose, all motion filtered out, glides along it)."""
    p, first, _, height, t = body(walk)
    q = mm.fk(smooth(walk, cutoff=cutoff)[0])[0]
    hips = t["left"]["hip"]
    lo, hi = p[first:, hips].min(0), p[first:, hips].max(0)
    assert (q[first:, hips] >= lo - 0.01 * height).all() and (q[first:, hips] <= hi + 0.01 * height).all()


def test_a_cutoff_below_what_the_filter_can_be_designed_for_is_refused(tmp_path, capsys):
    status, err = cli(capsys, "smooth", sample_path(), "-o", tmp_path / "t.bvh", "--cutoff", "1e-9")
    assert status == 2 and "the cutoff must lie from" in err and "Singular" not in err
    assert not (tmp_path / "t.bvh").exists()


def test_the_command_and_the_batch(tmp_path, capsys):
    out = tmp_path / "s.bvh"
    assert cli(capsys, "smooth", sample_path(), "-o", out)[0] == 0 and out.exists()
    status, err = cli(capsys, "smooth", sample_path(), "-o", tmp_path / "t.bvh", "--cutoff", "61")
    assert status == 2 and "below 60" in err and not (tmp_path / "t.bvh").exists()
    assert cli(capsys, "smooth", sample_path(), "-o", sample_path())[0] == 1  # never onto an input
    folder = tmp_path / "in"
    folder.mkdir()
    (folder / "a.bvh").write_bytes(sample_path().read_bytes())
    assert cli(capsys, "batch", "smooth", folder, "-o", tmp_path / "b", "--jobs", "1", "--cutoff", "5")[0] == 0
    assert (tmp_path / "b" / "a.bvh").exists()


@pytest.mark.parametrize("name", ["bandai1_walk_normal_001.bvh", "bandai2_walk_active_013.bvh", "bandai1_kick_normal_001.bvh"])
def test_at_30_fps_with_a_cutoff_of_2_5_a_planted_clip_stays_planted(name):
    """A 2.5 Hz low-pass smears a 30 fps foot's landing and lift-off into its contacts: each foot
    the filter made skate is put back where the source has it over its contacts (of the source
    and of its low-passed paths, a few frames grown), the leg turned onto it."""
    clip = corpus(name)
    assert round(1 / clip.frame_time) == 30
    planted, _ = edit(clip, [PlantFeet(start=1 if mm.is_tpose_frame0(clip, mm.fk(clip)[0]) else 0)])
    source = mm.fk(planted)[0]
    out, report = smooth(planted, cutoff=2.5)
    assert any(f["planted"] for f in report["feet"].values())
    for before, after in pivot_skates(source, mm.fk(out)[0], planted):
        assert after <= 1.5 * before, (before, after)
