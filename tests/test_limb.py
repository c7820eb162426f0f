"""Three-joint limb kernels (poles, bend-axis twists, the closed-form solve) against plain numpy and scipy, jitted and not."""

import numpy as np
import pytest

from mocap.edit.solve import CARRIES
from mocap.kernels import limb

SURE = np.radians(5.0)


def _unit(v):
    return v / np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-300)


def _bentness(limbs):
    u, v = limbs[:, 1] - limbs[:, 0], limbs[:, 2] - limbs[:, 1]
    x = np.clip(np.linalg.norm(np.cross(u, v), axis=1) / (np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1)) / np.sin(SURE), 0, 1)
    return x * x * (3 - 2 * x)


def _arc(a, b, v):
    t, c = np.cross(a, b), np.einsum("ni,ni->n", a, b)[:, None]
    return v * c + np.cross(t, v) + t * np.einsum("ni,ni->n", t, v)[:, None] / (1 + c)


def reference_poles(limbs, targets, hints):
    b, m, e = limbs[:, 0], limbs[:, 1], limbs[:, 2]
    axis = _unit(e - b)
    across = lambda v: v - np.einsum("ni,ni->n", v, axis)[:, None] * axis  # noqa: E731
    w = _bentness(limbs)[:, None]
    off = _unit(w * _unit(across(m - b)) + (1 - w) * _unit(across(hints)))
    return b + _arc(axis, _unit(targets - b), off) * np.linalg.norm(m - b, axis=1, keepdims=True)


def reference_twists(s, t):
    u0, u1 = s[:, 1] - s[:, 0], t[:, 1] - t[:, 0]
    n0, n1 = np.cross(u0, s[:, 2] - s[:, 1]), np.cross(u1, t[:, 2] - t[:, 1])
    a, b = _unit(u0), _unit(u1)
    m = _arc(a, b, n0)
    tau = np.arctan2(np.einsum("ni,ni->n", b, np.cross(m, n1)), np.einsum("ni,ni->n", m, n1))
    return tau * np.minimum(_bentness(s), _bentness(t))


@pytest.mark.parametrize("jitted", [True, False])
def test_limb_kernels_match_numpy(jitted):
    rng = np.random.default_rng(8)
    limbs, solved = rng.normal(size=(2000, 3, 3)), rng.normal(size=(2000, 3, 3))
    targets, hints = rng.normal(size=(2000, 3)), rng.normal(size=(2000, 3))
    poles, twists = np.empty((2000, 3)), np.empty(2000)
    (limb.capture_poles if jitted else limb.capture_poles.py_func)(poles, limbs, targets, hints, True, SURE)
    (limb.bend_twists if jitted else limb.bend_twists.py_func)(twists, limbs, solved, SURE)
    np.testing.assert_allclose(poles, reference_poles(limbs, targets, hints), atol=1e-9)
    np.testing.assert_allclose(twists, reference_twists(limbs, solved), atol=1e-9)


def _limb_pose(rng, n):
    """(positions (N, 4, 3), rotations (N, 4, 4), offsets of the middle and end joints, hinge axes (N, 3) in the
    upper joint's frame): a random parent, upper, middle, end chain posed consistently, scipy's quaternions."""
    from scipy.spatial.transform import Rotation

    r0, r1 = Rotation.random(n, random_state=rng.integers(1 << 30)), Rotation.random(n, random_state=rng.integers(1 << 30))
    o2, o3 = np.array([0.0, -0.45, 0.0]), np.array([0.0, -0.4, 0.05])
    bend = Rotation.from_rotvec(np.outer(rng.uniform(0.3, 2.0, n), [1.0, 0.0, 0.0]))  # knees bent (forwards) about x
    r2 = r1 * bend
    r3 = r2 * Rotation.random(n, random_state=rng.integers(1 << 30))
    hip = rng.normal(size=(n, 3))
    knee = hip + r1.apply(o2)
    end = knee + r2.apply(o3)
    positions = np.stack([hip - r0.apply([0.0, 0.1, 0.0]), hip, knee, end], axis=1)
    rotations = np.stack([r.as_quat(scalar_first=True) for r in (r0, r1, r2, r3)], axis=1)
    return positions, rotations, o2, o3


@pytest.mark.parametrize("jitted", [True, False])
def test_two_bone_kernel_reaches_its_targets_bending_about_the_hinge(jitted):
    """The closed-form limb solve, checked by scipy FK of its local rotations: the end on reachable
    targets, the middle joint turned only about the hinge axis, a held end keeps its world rotation,
    a target at the end's own place changes nothing, and a pole turns the middle joint its way."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(11)
    n = 500
    positions, rotations, o2, o3 = _limb_pose(rng, n)
    direction = _unit(rng.normal(size=(n, 3)))
    reach = rng.uniform(0.1, 0.8, n)  # between |o2| - |o3| and |o2| + |o3|
    targets = positions[:, 1] + direction * reach[:, None]
    run = limb.two_bone if jitted else limb.two_bone.py_func
    q = lambda a: Rotation.from_quat(a, scalar_first=True)  # noqa: E731
    for poles in (np.zeros((0, 3)), rng.normal(size=(n, 3))):
        local, sides = np.empty((n, 3, 4)), np.empty(n)
        run(local, sides, positions, rotations, np.array([[1.0, 0.0, 0.0]]), targets, np.ones(n, np.int8), poles, np.ones(n), False,
            np.zeros(0), np.radians(2.0), 0.0, 0.5)
        upper = q(rotations[:, 0]) * q(local[:, 0])
        middle = upper * q(local[:, 1])
        end = positions[:, 1] + upper.apply(o2) + middle.apply(o3)
        np.testing.assert_allclose(end, targets, atol=1e-9)
        turn = (q(local[:, 1]) * (q(rotations[:, 1]).inv() * q(rotations[:, 2])).inv()).as_rotvec()
        np.testing.assert_allclose(turn[:, 1:], 0.0, atol=1e-9)  # about x only
        np.testing.assert_allclose(np.abs(np.einsum("ni,ni->n", (middle * q(local[:, 2])).as_quat(scalar_first=True),
                                                    rotations[:, 3])), 1.0, atol=1e-9)  # the held end's world rotation
        assert set(np.unique(sides)) <= {-1.0, 1.0}
        if poles.size:  # the knee on the pole's side of the hip-target line
            line = _unit(targets - positions[:, 1])
            off = lambda p: (p - positions[:, 1]) - np.einsum("ni,ni->n", p - positions[:, 1], line)[:, None] * line  # noqa: E731
            knee = positions[:, 1] + upper.apply(o2)
            assert (np.einsum("ni,ni->n", off(knee), off(poles)) >= -1e-9).all()
    local, sides = np.empty((n, 3, 4)), np.empty(n)
    run(local, sides, positions, rotations, np.array([[1.0, 0.0, 0.0]]), positions[:, 3].copy(), np.ones(n, np.int8), np.zeros((0, 3)),
        np.zeros(n), True, np.zeros(0), np.radians(2.0), 0.0, 0.5)
    own = [q(rotations[:, 0]).inv() * q(rotations[:, 1]), q(rotations[:, 1]).inv() * q(rotations[:, 2]),
           q(rotations[:, 2]).inv() * q(rotations[:, 3])]
    for k in range(3):  # the end's own place: the pose given back (the end its own local rotation, hold 0)
        np.testing.assert_allclose(np.abs(np.einsum("ni,ni->n", local[:, k], own[k].as_quat(scalar_first=True))), 1.0, atol=1e-9)


def _straight_leg(n, bend_deg):
    """A planar leg (hip at the origin, thigh and shin 0.45 and 0.4 down -y) bent ``bend_deg`` (N,) about +x at the knee
    (negative: backwards), identity parent; positions (N, 4, 3), rotations (N, 4, 4) scalar-first."""
    from scipy.spatial.transform import Rotation

    bend = Rotation.from_rotvec(np.outer(np.radians(bend_deg), [1.0, 0.0, 0.0]))
    knee = np.tile([0.0, -0.45, 0.0], (n, 1))
    ankle = knee + bend.apply([0.0, -0.4, 0.0])
    positions = np.stack([np.tile([0.0, 0.1, 0.0], (n, 1)), np.zeros((n, 3)), knee, ankle], axis=1)
    unit = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    rotations = np.stack([unit, unit, bend.as_quat(scalar_first=True), bend.as_quat(scalar_first=True)], axis=1)
    return positions, rotations


def _bends(local):
    """Signed knee bends (N,) degrees about +x from the middle joint's local rotations (N, 3, 4)."""
    from scipy.spatial.transform import Rotation

    return np.degrees(Rotation.from_quat(local[:, 1], scalar_first=True).as_rotvec()[:, 0])


@pytest.mark.parametrize("jitted", [True, False])
def test_a_slightly_hyperextended_knee_bends_forwards_never_further_back(jitted):
    """A capture whose knee is 6 degrees past straight, its ankle pulled towards the hip: of the two bends that reach,
    the forwards one, however the frames before bent; a target as far as the capture's ankle keeps its bend."""
    run = limb.two_bone if jitted else limb.two_bone.py_func
    n = 40
    positions, rotations = _straight_leg(n, np.full(n, -6.0))
    pull = np.linspace(0.0, 0.08, n)  # the ankle drawn up towards the hip, frame by frame
    targets = positions[:, 3] * (1.0 - pull[:, None])
    local, sides = np.empty((n, 3, 4)), np.empty(n)
    restart = np.zeros(n, np.int8)
    restart[0] = 1
    run(local, sides, positions, rotations, np.array([[1.0, 0.0, 0.0]]), targets, restart, np.zeros((0, 3)), np.ones(n), False,
        np.zeros(0), np.radians(2.0), 0.0, 0.5)
    bends = _bends(local)
    assert abs(bends[0] + 6.0) < 1e-6  # the capture's own place: its own bend
    assert (bends >= -6.0 - 1e-6).all() and bends[-1] > 20.0  # never further back; bent forwards once pulled in


def test_a_pole_at_the_knee_keeps_a_knee_bent_off_its_hinge_in_its_own_plane():
    """A knee bent 5 degrees sideways (about z, its hinge x), its ankle pulled towards the hip: about the hinge the bend
    swivels the knee far round the hip-ankle line; with a pole at the knee itself (``pole_axes``) the leg bends in its own
    plane, the knee's side and the thigh's twist kept. A row of NaN is a row without a pole: the hinge's solve exactly."""
    from scipy.spatial.transform import Rotation

    from mocap.edit.limb import pole_axes, two_bone

    n = 30
    bend = Rotation.from_rotvec(np.tile([0.0, 0.0, np.radians(5.0)], (n, 1)))
    knee = np.tile([0.0, -0.45, 0.0], (n, 1))
    positions = np.stack([np.tile([0.0, 0.1, 0.0], (n, 1)), np.zeros((n, 3)), knee, knee + bend.apply([0.0, -0.4, 0.0])], axis=1)
    unit = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    rotations = np.stack([unit, unit, bend.as_quat(scalar_first=True), bend.as_quat(scalar_first=True)], axis=1)
    targets = positions[:, 3] * (1.0 - np.linspace(0.0, 0.05, n))[:, None]
    hinge, parents, frames = np.array([1.0, 0.0, 0.0]), np.array([-1, 0, 1, 2]), np.arange(1, n + 1)

    def knee_sides(local):  # degrees the knee turned round the hip-target line, and the thigh's turn about its own bone
        upper = Rotation.from_quat(local[:, 0], scalar_first=True)
        line = _unit(targets)
        off = lambda p: p - np.einsum("ni,ni->n", p, line)[:, None] * line  # noqa: E731
        a, b = _unit(off(upper.apply([0.0, -0.45, 0.0]))), _unit(off(knee))
        twist = upper.as_rotvec() @ [0.0, -1.0, 0.0]
        return np.degrees(np.arccos(np.clip(np.einsum("ni,ni->n", a, b), -1, 1))), np.degrees(np.abs(twist))

    _, plain, _ = two_bone(positions, rotations, parents, (1, 2, 3), hinge, targets, frames, hold_end=True)
    poles = positions[:, 2] + _unit(positions[:, 2] - np.einsum("ni,ni->n", positions[:, 2], _unit(targets))[:, None] * _unit(targets))
    axes = pole_axes(positions[:, 1], rotations[:, 1], targets, poles, hinge)
    _, poled, _ = two_bone(positions, rotations, parents, (1, 2, 3), axes, targets, frames, poles, hold_end=True)
    assert knee_sides(plain)[0].max() > 60.0  # (swivelled round the line)
    swivel, twist = knee_sides(poled)
    assert swivel.max() < 0.1 and twist.max() < 0.1
    none = np.full((n, 3), np.nan)
    _, same, _ = two_bone(positions, rotations, parents, (1, 2, 3), pole_axes(positions[:, 1], rotations[:, 1], targets, none, hinge),
                          targets, frames, none, hold_end=True)
    np.testing.assert_array_equal(same, plain)


@pytest.mark.parametrize("jitted", [True, False])
def test_a_bend_forced_to_the_other_side_crosses_at_most_max_step_a_frame(jitted):
    """A knee 6 degrees past straight whose target asks for 70 degrees forwards at once crosses at ``max_step`` a
    frame (from the pose's own bend at the restart) until it has caught up, then follows the target."""
    run = limb.two_bone if jitted else limb.two_bone.py_func
    n = 20
    positions, rotations = _straight_leg(n, np.full(n, -6.0))
    goal = np.array([0.0, -0.85, 0.0]) * np.cos(np.radians(35.0))  # about 70 degrees of bend
    targets = np.tile(goal, (n, 1))
    restart = np.zeros(n, np.int8)
    restart[0] = 1
    local, sides = np.empty((n, 3, 4)), np.empty(n)
    step = np.radians(5.0)
    run(local, sides, positions, rotations, np.array([[1.0, 0.0, 0.0]]), targets, restart, np.zeros((0, 3)), np.ones(n), False,
        np.zeros(0), np.radians(2.0), step, 0.0)
    bends = np.concatenate([[-6.0], _bends(local)])
    assert (np.abs(np.diff(bends)) <= 5.0 + 1e-6).all()
    assert abs(bends[-1] - 70.0) < 0.5 and abs(bends[1] + 1.0) < 1e-6


@pytest.mark.parametrize("jitted", [True, False])
def test_ramped_corrections_change_at_most_their_rate_and_ease_out_at_the_edges(jitted):
    """Needs of 1.0 spread to their neighbours at 0.25 a row and come down to 0.25 at each run's first and last rows
    (frames beyond are uncorrected; there one falls short), but not at the clip's first frame."""
    run = limb.ramped if jitted else limb.ramped.py_func
    values = np.zeros(12)
    values[[1, 6]] = 1.0
    restart = np.zeros(12, np.int8)
    restart[[0, 5]] = 2, 1  # rows 0-4 start the clip, rows 5-11 a run of their own
    out = np.empty(12)
    run(out, values, restart, 0.25)
    np.testing.assert_allclose(out, [0.75, 1.0, 0.75, 0.5, 0.25, 0.25, 0.5, 0.75, 0.5, 0.25, 0.0, 0.0])


def _quats(rng, shape):
    q = rng.normal(size=shape + (4,))
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


@pytest.mark.parametrize("jitted", [True, False])
def test_bend_normals_sum_in_the_upper_joints_frame(jitted):
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(11)
    positions, rotations = rng.normal(size=(50, 5, 3)), _quats(rng, (50, 5))
    out = np.empty(3)
    (limb.bend_normal if jitted else limb.bend_normal.py_func)(out, positions, rotations, 1, 3, 4)
    normal = Rotation.from_quat(rotations[:, 1][:, [1, 2, 3, 0]]).inv().apply(
        np.cross(positions[:, 3] - positions[:, 1], positions[:, 4] - positions[:, 3]))
    np.testing.assert_allclose(out, normal.sum(0), atol=1e-12)


def _slerp_from_identity(q, t):  # scipy's, the short way round
    from scipy.spatial.transform import Rotation
    q = np.where(q[..., :1] < 0, -q, q)
    angle = 2.0 * np.arccos(np.clip(q[..., 0], -1.0, 1.0))
    axis = q[..., 1:] / np.maximum(np.linalg.norm(q[..., 1:], axis=-1, keepdims=True), 1e-300)
    return Rotation.from_rotvec(axis * (t * angle)[..., None])


@pytest.mark.parametrize("jitted", [True, False])
def test_the_eased_layer_carries_the_held_correction_on_at_its_rate_and_grows_it_along_the_weights(jitted):
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(12)
    n, k, first, last = 30, 3, 10, 19
    before = _quats(rng, (n, k))
    turn = Rotation.from_rotvec(np.cumsum(rng.normal(scale=0.05, size=(n, k, 3)), axis=0))  # the correction, changing smoothly
    solved = (turn * Rotation.from_quat(before[..., [1, 2, 3, 0]])).as_quat()[..., [3, 0, 1, 2]]
    weights = np.clip(np.minimum(np.arange(n) + 1.0, n - np.arange(n)) / 11.0, 0.0, 1.0)
    eased = np.flatnonzero(weights < 1.0)
    assert first == np.flatnonzero(weights >= 1.0)[0] and last == np.flatnonzero(weights >= 1.0)[-1]
    carried = rng.uniform(-3.0, 3.0, n)
    out = np.empty((eased.size, k, 4))
    (limb.eased_layer if jitted else limb.eased_layer.py_func)(out, before, solved, weights, carried, eased, first, last)
    for e, row in enumerate(eased):
        edge, inner = (last, last - 1) if row > first else (first, first + 1)
        rate = turn[edge] * turn[inner].inv() if row > first else turn[inner] * turn[edge].inv()
        w = weights[row]
        ahead = _slerp_from_identity(rate.as_quat()[..., [3, 0, 1, 2]], np.full(k, carried[row]))
        layer = _slerp_from_identity((ahead * turn[edge]).as_quat()[..., [3, 0, 1, 2]], np.full(k, w))
        want = (layer * Rotation.from_quat(before[row][:, [1, 2, 3, 0]])).as_quat()[:, [3, 0, 1, 2]]
        np.testing.assert_allclose(np.abs(np.einsum("ki,ki->k", out[e], want)), 1.0, atol=1e-12)


@pytest.mark.parametrize("carry", CARRIES)
def test_an_eased_correction_meets_the_hold_at_the_holds_rate_whatever_it_carries(carry):
    """``mocap.edit.solve._layer``'s eases, however little of the hold's rate they carry on: the
    correction's turn a frame into and out of the hold is the hold's own (the capture's window
    edge turned 130 -> 640 deg/s in one frame where a run carried none)."""
    from scipy.spatial.transform import Rotation
    from mocap.edit.solve import _carried
    from mocap.edit.tasks import window_weights

    n, ease = 60, 20
    weights = window_weights(n, 0, n, ease, ease)
    held = np.flatnonzero(weights >= 1.0)
    rate = np.radians(5.0)  # a frame, about one axis: the body runs past a fixed goal
    turn = Rotation.from_rotvec(np.outer(np.radians(40.0) + rate * (np.arange(n) - held[0]), [0.0, 0.0, 1.0]))
    before = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1, 1))
    solved = turn.as_quat()[:, None, [3, 0, 1, 2]]
    eased = np.flatnonzero(weights < 1.0)
    out = np.empty((eased.size, 1, 4))
    limb.eased_layer(out, before, solved, weights, _carried(weights, held, (carry,))[0], eased, held[0], held[-1])
    layered = solved.copy()
    layered[eased] = out
    angle = Rotation.from_quat(layered[:, 0][:, [1, 2, 3, 0]]).as_rotvec()[:, 2]  # (about Z, signed)
    steps = np.diff(angle)
    edges = [held[0] - 1, held[-1]]  # the steps into the first held row and out of the last
    np.testing.assert_allclose(steps[edges], rate, rtol=0.2)


@pytest.mark.parametrize("jitted", [True, False])
def test_bend_sines_are_the_bends_along_the_hinge_carried_by_the_upper_bone(jitted):
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(14)
    positions, rotations = rng.normal(size=(20, 6, 3)), _quats(rng, (20, 6))
    limbs, hinges = np.array([[0, 1, 2], [3, 4, 5]]), _unit(rng.normal(size=(2, 3)))
    frames, scales = np.array([2, 5, 6, 19]), np.array([1.5, 0.5])
    out = np.empty((4, 2))
    (limb.bend_sines if jitted else limb.bend_sines.py_func)(out, positions, rotations, frames, limbs, hinges, scales)
    for k, (a, b, c) in enumerate(limbs):
        p = positions[frames]
        normal = np.cross(p[:, b] - p[:, a], p[:, c] - p[:, b])
        axis = Rotation.from_quat(rotations[frames, a][:, [1, 2, 3, 0]]).apply(hinges[k])
        np.testing.assert_allclose(out[:, k], np.einsum("ni,ni->n", normal, axis) / scales[k], atol=1e-12)


def test_a_reach_pole_is_for_a_hand_or_foot_and_must_be_points(walk):
    """``Reach(pole=...)``: a hand's or foot's only, finite points in the clip's reach (rows of NaN: none there)."""
    from mocap.edit import Reach, edit

    goal = walk.fk().positions[1:11, walk.skeleton.names.index("Head")]
    with pytest.raises(ValueError, match="a pole is for a hand or foot"):
        edit(walk, [Reach("head", goal, 1, 11, pole=(0.0, 0.0, 0.0))])
    with pytest.raises(ValueError, match="pole must be finite"):
        edit(walk, [Reach("left_foot", goal, 1, 11, pole=np.full((10, 3), np.inf))])
