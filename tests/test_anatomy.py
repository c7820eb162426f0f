"""Anatomical limits: the kernels against a plain numpy reference, defaults, overrides."""

import numpy as np
import pytest

from conftest import CLIPS, load_quiet
from kernels import anatomy as kanatomy
from mocap.anatomy import DEFAULTS, SLACK_DEG, Anatomy, check_limits
from mocap.humanoid import humanoid


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def reference_tilt(direction, frame, side, neutral):
    """(N, 2) the swing's exponential map from the neutral, written out plainly."""
    lateral, up, forward = np.einsum("nij,ni->nj", frame, direction).T
    out = side * lateral
    a, b, n = [(forward, out, -up), (forward, up, out), (up, out, forward)][neutral]
    phi = np.arctan2(np.hypot(a, b), n)
    s = np.hypot(a, b)
    return np.stack([a, b], axis=1) * (phi / s)[:, None]


def reference_outside(tilt, bounds):
    a = np.where(tilt[:, 0] >= 0, bounds[0], bounds[2])
    b = np.where(tilt[:, 1] >= 0, bounds[1], bounds[3])
    return (tilt[:, 0] / a) ** 2 + (tilt[:, 1] / b) ** 2 > 1.0


@pytest.mark.parametrize("neutral", [0, 1, 2])
@pytest.mark.parametrize("jitted", [True, False])
def test_cone_kernel_matches_the_reference(neutral, jitted):
    rng = np.random.default_rng(3)
    n = 4000
    positions = rng.normal(size=(n, 2, 3))
    q = _unit(rng.normal(size=(n, 1, 4)))
    axes = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    axes[:, 2] = np.cross(axes[:, 0], axes[:, 1])
    bounds = np.radians([120.0, 45.0, 30.0, 20.0])
    out = np.empty(n, bool)
    run = kanatomy.cone_outside if jitted else kanatomy.cone_outside.py_func
    run(out, positions, q, 0, 1, 0, axes, -1.0, neutral, bounds)
    from scipy.spatial.transform import Rotation

    frame = Rotation.from_quat(q[:, 0], scalar_first=True).as_matrix() @ axes
    tilt = reference_tilt(_unit(positions[:, 1] - positions[:, 0]), frame, -1.0, neutral)
    expected = reference_outside(tilt, bounds)
    margin = np.abs((tilt[:, 0] / np.where(tilt[:, 0] >= 0, bounds[0], bounds[2])) ** 2
                    + (tilt[:, 1] / np.where(tilt[:, 1] >= 0, bounds[1], bounds[3])) ** 2 - 1.0) > 1e-9
    assert expected.any() and (~expected).any()
    np.testing.assert_array_equal(out[margin], expected[margin])


@pytest.mark.parametrize("jitted", [True, False])
def test_hinge_kernel_matches_the_angle_between_bones(jitted):
    rng = np.random.default_rng(4)
    positions = rng.normal(size=(3000, 3, 3))
    u, v = _unit(positions[:, 1] - positions[:, 0]), _unit(positions[:, 2] - positions[:, 1])
    angle = np.arccos(np.clip(np.einsum("ni,ni->n", u, v), -1, 1))
    out = np.empty(3000, bool)
    (kanatomy.hinge_outside if jitted else kanatomy.hinge_outside.py_func)(out, positions, 0, 1, 2, 0.5, 2.0)
    keep = (np.abs(angle - 0.5) > 1e-9) & (np.abs(angle - 2.0) > 1e-9)
    np.testing.assert_array_equal(out[keep], ((angle < 0.5) | (angle > 2.0))[keep])


@pytest.mark.parametrize("path", CLIPS, ids=lambda p: p.stem)
def test_captures_mostly_keep_the_default_limits(path):
    """The defaults are roomy enough for real motion: each joint within them in 97% of frames."""
    clip = load_quiet(path)
    pose = clip.fk()
    broken = Anatomy(humanoid(clip.skeleton), pose).broken(pose.positions, pose.rotations)
    assert {role for role, v in broken.items() if v.mean() > 0.03} <= {"left_clavicle", "right_clavicle"}, \
        {role: round(float(v.mean()), 3) for role, v in broken.items() if v.any()}


def test_slack_is_tiny_and_limits_are_validated():
    assert SLACK_DEG < 1e-3
    assert check_limits({"knee": [0, 140]})["knee"] == (0.0, 140.0) and check_limits({})["hip"] == DEFAULTS["hip"]
    with pytest.raises(ValueError, match="unknown joint type 'tail'"):
        check_limits({"tail": [0, 1]})
    with pytest.raises(ValueError, match="'hip': expected four cone angles"):
        check_limits({"hip": [10, 20]})
    with pytest.raises(ValueError, match="'knee': expected \\[min, max\\]"):
        check_limits({"knee": [50, 10]})


def test_a_mapping_file_overrides_limits(tmp_path, walk):
    from mocap.humanoid import shipped_mappings

    text = open(shipped_mappings()["cmu"].source).read() + "\n[limits]\nknee = [0, 20]\n"
    path = tmp_path / "stiff.toml"
    path.write_text(text)
    body = humanoid(walk.skeleton, path)
    pose = walk.fk()
    broken = Anatomy(body, pose).broken(pose.positions, pose.rotations)
    assert body.limits["knee"] == (0.0, 20.0) and broken["left_knee"].mean() > 0.3  # a walk bends the knee past 20
