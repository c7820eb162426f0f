"""Re-pose a clip with FABRIK: move end effectors onto targets, write the rotations back.

``solve_chain`` (one effector, a chain from a fixed base) and ``solve_tree`` (several effectors
meeting at sub-bases) are the per-``Motion`` entry points over the kernels: joints chosen by
name, a target per frame, a frame range solved in one call (each frame from its captured pose,
so the edit keeps the capture's style), a new ``Motion`` back with the joints off the solved
part and the frames outside the range bit-identical, and a per-frame record.

Rotations come back through ``kernels.pose``: each re-posed joint aims its bone at the solved
position of the next joint with a swing applied to its captured rotation (the bone's twist is
kept), joints that aim at nothing keep their local rotation, and Euler channels are written in
each joint's own order, continuous over frames. Joints at zero distance from their parent
(CMU's LHipJoint) cannot aim: they move rigidly and their parent aims past them.
"""

from typing import NamedTuple

import numpy as np

from mocap.kernels.fabrik_tree import solve_trees
from mocap.kernels.pose import KEEP_LOCAL, KEEP_WORLD, positions_to_rotations, quats_to_euler_continuous
from mocap.kernels import limb as limb_kernels
from mocap.anatomy import Anatomy
from mocap.arrays import norms
from mocap.chains import TOLERANCE, check_settings, refusal, solve_checked
from mocap.messages import shown
from mocap.humanoid import humanoid

_COINCIDENT = 1e-9  # skeleton units: a bone shorter than this over the whole range has no direction
BEND_SURE = np.radians(5.0)  # a limb bent this much has a bend direction worth keeping


class IKReport(NamedTuple):
    """Per solved frame: frames (N,) indices, iterations (N,), residual (N,) largest effector
    distance to its target in the skeleton's units, reached (N,) bool (residual <= tolerance)."""

    frames: np.ndarray
    iterations: np.ndarray
    residual: np.ndarray
    reached: np.ndarray


def chain_joints(skeleton, base, effector):
    """Joint indices from ``base`` down to ``effector`` (names or indices), base first."""
    b, e = skeleton.index(base), skeleton.index(effector)
    path = [e]
    while path[-1] != b:
        if path[-1] < 0:
            raise ValueError(f"{skeleton.names[b]!r} is not an ancestor of {skeleton.names[e]!r}")
        path.append(int(skeleton.parents[path[-1]]))
    if len(path) < 2:
        raise ValueError("a chain needs at least two joints (base and effector differ)")
    return np.array(path[::-1])


def write_rotations(motion, frames, joints, local):
    """The motion with new local rotations ``local`` (N, K, 4) for ``joints`` (K,) (each with three
    rotation channels) at ``frames`` (N,) ascending, written as Euler channels in each joint's
    order, continuous over each run of consecutive frames and with the captured frame before it."""
    sk = motion.skeleton
    restart = np.ones(frames.size, bool)
    restart[1:] = np.diff(frames) != 1
    cols = sk.rot_cols[joints]
    reference = np.zeros((frames.size, joints.size, 3))
    reference[restart] = np.deg2rad(motion.channels[np.maximum(frames[restart] - 1, 0)[:, None, None], cols[None]])
    angles = np.empty((frames.size, joints.size, 3))
    quats_to_euler_continuous(angles, np.ascontiguousarray(local), np.ascontiguousarray(sk.rot_axes[joints]), reference, restart)
    channels = motion.channels.copy()
    rows = slice(frames[0], frames[-1] + 1) if frames.size and frames[-1] - frames[0] == frames.size - 1 else frames[:, None]
    channels[rows, cols.ravel()] = np.rad2deg(angles).reshape(frames.size, cols.size)  # (a slice of rows: no index per value)
    return motion.with_channels(channels)


class _Frames:
    """The pose of the frames being solved, of ``joints`` and their ancestors (default all):
    ``pose`` holds K joints, skeleton joint j in column ``col[j]``. From a ``Motion``'s
    captured frames, or (``pose=``) from a ``WorldPose`` of all joints already computed (an
    edit's working pose)."""

    def __init__(self, motion, frames, joints=None, pose=None):
        sk = motion.skeleton
        self.motion = motion
        try:
            self.index = np.arange(motion.n_frames)[frames if frames is not None else slice(None)]
        except IndexError as e:
            raise ValueError(f"frames {shown(frames)}: {e}") from None
        if self.index.ndim != 1 or (np.diff(self.index) <= 0).any():
            raise ValueError(f"frames must be a slice or ascending frame indices without repeats, found {shown(frames)}")
        self.clip = motion.with_channels(motion.channels[self.index])
        self.pose = self.clip.fk(joints=joints) if pose is None else pose
        self.col = np.full(sk.n_joints, -1)
        self.col[self.pose.joints] = np.arange(self.pose.joints.size)
        up = sk.parents[self.pose.joints]
        self.parents = np.where(up >= 0, self.col[np.maximum(up, 0)], -1).astype(np.int32)

    def targets(self, targets, what):
        """``targets`` (3,) or (N, 3) as (N, 3), checked; ``what`` names the argument in errors."""
        targets = np.asarray(targets, np.float64)
        if targets.shape == (3,):
            targets = np.broadcast_to(targets, (self.index.size, 3))
        if targets.shape != (self.index.size, 3):
            raise ValueError(f"{what} must have shape (3,) or ({self.index.size}, 3), found {targets.shape}")
        bad = np.flatnonzero(~np.isfinite(targets).all(1))
        if bad.size:
            raise ValueError(f"{what} must be finite; found {shown(targets[bad[0]].tolist())} for frame {self.index[bad[0]]}")
        return targets

    def bone_lengths(self, joints):
        """(N, len(joints)) captured distance of each joint to its parent (0 for a root)."""
        pos, c = self.pose.positions, self.col[joints]
        parents = self.parents[c]
        return np.where(parents >= 0, norms(pos[:, c] - pos[:, np.maximum(parents, 0)]), 0.0)

    def rotations(self, new_pos, aim, effectors, targets, twist=None):
        """``(joints (K',), local (N, K', 4), residual (N,))``: the new local rotations of the
        joints that aim towards ``new_pos`` (N, K, 3) (then turn by ``twist`` (N, K) radians about
        their new bones) or hold their world rotation. aim: (K,) codes over the pose's columns
        (see ``kernels.pose.positions_to_rotations``). The residual is measured on the placed
        pose (FK of the new rotations), not taken from the solver. effectors: (E,) skeleton
        joints; targets: (N, E, 3)."""
        sk = self.motion.skeleton
        changed = np.flatnonzero(aim != KEEP_LOCAL)
        joints = self.pose.joints[changed]
        short = [sk.names[j] for j in joints if (sk.rot_cols[j] < 0).any()]
        if short:
            raise ValueError(f"joints {short} have fewer than three rotation channels and cannot be re-posed")
        src_pos, src_rot = self.pose.positions, self.pose.rotations
        local = np.empty_like(src_rot)
        placed = np.empty_like(src_pos)
        twist = np.zeros(src_pos.shape[:2]) if twist is None else twist
        positions_to_rotations(placed, np.empty_like(src_rot), local, src_rot, src_pos, new_pos, twist, self.parents, aim)
        residual = norms(placed[:, self.col[effectors]] - targets).max(1)
        return joints, local[:, changed], residual

    def write_back(self, new_pos, aim, effectors, targets, tolerance, iterations, twist=None):
        """The Motion re-posed by ``rotations`` (same arguments) and its IKReport."""
        joints, local, residual = self.rotations(new_pos, aim, effectors, targets, twist)
        edited = write_rotations(self.motion, self.index, joints, local)
        return edited, IKReport(self.index, iterations, residual, residual <= tolerance)


def capture_poles(limb, targets, hint=None):
    """(N, 3) poles keeping three-joint limbs (N, 3, 3) bending where the capture bent them
    (``kernels.limb.capture_poles``; ``hint`` (N, 3) where the capture holds them straight)."""
    poles = np.empty((len(limb), 3))
    limb_kernels.capture_poles(poles, np.ascontiguousarray(limb), np.ascontiguousarray(targets),
                               np.ascontiguousarray(limb[:, 1] if hint is None else hint), hint is not None, BEND_SURE)
    return poles


def bend_twists(captured, solved):
    """(N,) the upper bones' twists keeping the captured bend axes (``kernels.limb.bend_twists``)."""
    twists = np.empty(len(captured))
    limb_kernels.bend_twists(twists, np.ascontiguousarray(captured), np.ascontiguousarray(solved), BEND_SURE)
    return twists


def _joint_like(value):
    """Whether ``value`` names a joint (a name or an index) rather than giving points."""
    return isinstance(value, (str, int, np.integer)) and not isinstance(value, bool)


def solve_chain(motion, effector, targets, base, *, frames=None, tolerance=None, max_iterations=50, min_change=0.0,
                pole=None, bend_hint=None, limits=None, anatomy=False, hold_orientation=False, keep_bend_axis=False):
    """Move ``effector`` onto ``targets`` by re-posing the joints from ``base`` (fixed) down to it.

    effector, base: joint names or indices. targets: (3,) one world point, or (N, 3) one per frame
    of ``frames`` (a slice or frame indices, default all).
    tolerance, max_iterations, min_change: as every solve takes them (``mocap.chains``), in the
    skeleton's units; the default tolerance is ``TOLERANCE`` times the chain's length.
    pole: (3,) or (N, 3) world point the chain's middle joint turns towards (which way an elbow or
    knee points), or ``"capture"``: the way it pointed in the capture, and where the capture holds
    the limb nearly straight, towards ``bend_hint`` ((3,) or (N, 3) a direction; default: the
    capture's anyway).
    limits: ``{joint name or index: mocap.Limit}`` for joints of the chain (each limiting the bone
    it starts), each about the joint's captured bone direction in that frame (how far the edit
    may bend it away from the capture), joints not named free. anatomy: the humanoid's
    anatomical limits instead (``mocap.anatomy``, with its mapping file's ``[limits]`` over the
    defaults: hip, shoulder and clavicle cones in the pelvis's or chest's frame, knee and elbow
    hinges about the axis they bend about in the capture, ankle and wrist cones; see
    ``Anatomy.chain_limits``). Neither is combined with ``pole``.
    hold_orientation: the effector keeps its captured world rotation (a planted foot stays as it
    was on the ground) instead of its local one. keep_bend_axis: for a three-joint limb, twist the
    upper bone so that the middle joint bends about the axis it bent about in the capture (no
    elbow bending sideways in its upper arm's frame); not combined with limits.
    Returns ``(Motion, IKReport)``.
    """
    if _joint_like(targets):
        raise ValueError(f"solve_chain(motion, effector, targets, base): targets must be points, found the joint {targets!r}")
    if isinstance(limits, str):
        raise ValueError(f"limits must be {{joint: Limit}} (or anatomy=True), found {limits!r}")
    settings = check_settings(tolerance, max_iterations, min_change)
    chain = chain_joints(motion.skeleton, base, effector)
    f = _Frames(motion, frames, chain)
    return f.write_back(*_solve(f, chain, targets, settings, pole, bend_hint, limits, anatomy, hold_orientation, keep_bend_axis))


def chain_rotations(motion, pose, frames, effector, targets, base, settings, *, pole=None, bend_hint=None, hold_orientation=False,
                    keep_bend_axis=False):
    """``solve_chain`` on a pose already computed: ``pose`` a ``WorldPose`` of all joints at
    ``frames`` (N,) (an edit's working pose, not necessarily ``motion``'s FK), ``settings`` checked
    (``mocap.chains.Settings``), the same options but limits.
    Returns ``(joints (K,), local rotations (N, K, 4), IKReport)`` for the joints re-posed, the
    motion itself unchanged."""
    chain = chain_joints(motion.skeleton, base, effector)
    f = _Frames(motion, frames, pose=pose)
    new_pos, aim, effectors, goal, tolerance, iterations, twist = _solve(f, chain, targets, settings, pole, bend_hint, None, False,
                                                                         hold_orientation, keep_bend_axis)
    joints, local, residual = f.rotations(new_pos, aim, effectors, goal, twist)
    return joints, local, IKReport(f.index, iterations, residual, residual <= tolerance)


def _solve(f, chain, targets, settings, pole, bend_hint, limits, anatomy, hold_orientation, keep_bend_axis):
    """FABRIK on ``chain`` over the frames of ``f``: the arguments of ``_Frames.write_back``."""
    sk = f.motion.skeleton
    targets = f.targets(targets, "targets")
    if not f.index.size:  # no frames: nothing moves
        keep = np.full(f.pose.positions.shape[1], KEEP_LOCAL, np.int32)
        return f.pose.positions, keep, chain[-1:], targets[:, None], 0.0, np.zeros(0, np.int64), None
    lengths = f.bone_lengths(chain[1:]).max(0)
    named = chain[np.concatenate([[True], lengths > _COINCIDENT])]  # rigidly carried joints dropped
    if named.size < 2:
        raise ValueError(f"the chain {sk.names[chain[0]]!r} to {sk.names[chain[-1]]!r} has no length")
    points = f.col[named]  # from here on, columns of the pose
    src_pos = f.pose.positions
    if isinstance(pole, str):
        if pole != "capture" or points.size != 3:
            raise ValueError(f"pole must be points or 'capture' (for a three-joint limb), found {pole!r} for {points.size} joints")
        poles = capture_poles(src_pos[:, points], targets, None if bend_hint is None else f.targets(bend_hint, "bend_hint"))
    else:
        poles = None if pole is None else f.targets(pole, "pole")
    by_bone = starts = limit_frames = None
    if (limits or anatomy) and pole is not None:
        raise ValueError("give either limits or a pole, not both (turning to the pole could break a limit)")
    if limits and anatomy:
        raise ValueError("give either limits or anatomy=True, not both")
    if anatomy:
        per_bone, starts, limit_frames = Anatomy(humanoid(sk), f.clip.fk()).chain_limits(named, src_pos[:, points],
                                                                                         f.pose.rotations, f.col)
        by_bone = dict(enumerate(per_bone))
    elif limits:
        if not isinstance(limits, dict):
            raise ValueError(f"limits must be {{joint name or index: Limit}}, found {shown(limits)}")
        bone = {int(j): k for k, j in enumerate(named[:-1])}
        keyed = {}
        for joint, limit in limits.items():
            try:
                keyed[bone[sk.index(joint)]] = limit
            except (KeyError, IndexError, TypeError):
                raise ValueError(f"limits name {shown(joint)}, which starts no bone of the chain "
                                 f"{sorted(sk.names[j] for j in named[:-1])}") from None
        by_bone = keyed
    sol, tolerance = solve_checked(src_pos[:, points], targets, settings, poles, by_bone, starts, limit_frames)
    new_pos = src_pos.copy()
    new_pos[:, points] = sol.positions
    aim = np.full(src_pos.shape[1], KEEP_LOCAL, np.int32)
    aim[points[:-1]] = points[1:]
    if hold_orientation:
        aim[f.col[chain[-1]]] = KEEP_WORLD
    twist = None
    if sol.twists is not None:
        twist = np.zeros(src_pos.shape[:2])
        twist[:, points[:-1]] = sol.twists
    elif keep_bend_axis and points.size == 3:
        twist = np.zeros(src_pos.shape[:2])
        twist[:, points[0]] = bend_twists(src_pos[:, points], sol.positions)
    return new_pos, aim, chain[-1:], targets[:, None], tolerance, sol.iterations, twist


WEIGHTS = (1e-6, 1e6)  # the effector weights solve_tree takes


def solve_tree(motion, targets, base, *, frames=None, weights=None, tolerance=None, max_iterations=50,
               min_change=0.0):
    """Move several effectors at once through their shared sub-bases, ``base`` held fixed.

    targets: ``{effector: (3,) or (N, 3)}`` by joint name. weights: ``{effector: w}`` (``WEIGHTS``)
    for the sub-base centroids (default 1 each): where targets pull a sub-base apart, heavier effectors
    get closer. tolerance: largest effector distance counted as reached, in the skeleton's
    units (default ``TOLERANCE`` times the longest base-to-effector chain's length); with
    max_iterations and min_change as every solve takes them (``mocap.chains``). Returns
    ``(Motion, IKReport)``.
    """
    sk = motion.skeleton
    if not targets:
        raise ValueError("solve_tree needs at least one effector target")
    b = sk.index(base)
    names = list(targets)
    effectors = [sk.index(e) for e in names]
    chains = [chain_joints(sk, b, e) for e in effectors]
    joints = np.unique(np.concatenate(chains))  # ascending, so parents come first; joints[0] == b
    local = np.full(sk.n_joints, -1, np.int32)
    local[joints] = np.arange(joints.size)
    parents = np.where(joints == b, -1, local[sk.parents[joints]]).astype(np.int32)
    weights = weights or {}
    if not all(WEIGHTS[0] <= w <= WEIGHTS[1] for w in weights.values()) or set(weights) - set(names):
        raise ValueError(f"weights must lie in {WEIGHTS[0]:g} to {WEIGHTS[1]:g} (only their ratios matter: their sums stay "
                         f"finite) and name effectors among {names}, found {shown(weights)}")
    settings = check_settings(tolerance, max_iterations, min_change)
    effector_of = np.full(joints.size, -1, np.int32)
    subtree = np.zeros(joints.size)
    for row, (name, e) in enumerate(zip(names, effectors)):
        effector_of[local[e]] = row
        k = local[e]
        while k >= 0:
            subtree[k] += weights.get(name, 1.0)
            k = parents[k]
    f = _Frames(motion, frames)
    goal = np.stack([f.targets(targets[n], f"targets[{n!r}]") for n in names], axis=1)  # (N, E, 3)
    start = np.ascontiguousarray(f.pose.positions[:, joints])
    lengths = f.bone_lengths(joints)
    tolerance = settings.tolerance
    if tolerance is None:
        tolerance = TOLERANCE * max(lengths[:, np.isin(joints, c)].sum(1).max(initial=0.0) for c in chains)
    out = np.empty(start.shape)
    iterations = np.empty(f.index.size, np.int64)
    status = np.empty(f.index.size, np.int64)
    solve_trees(out, iterations, np.empty(f.index.size), status, start, lengths, parents, effector_of, subtree, goal, tolerance,
                settings.max_iterations, settings.min_change)
    if np.count_nonzero(status):  # each effector's targets as a path of the trees' (frames')
        raise refusal(status, start, goal.transpose(1, 0, 2))
    new_pos = f.pose.positions.copy()
    new_pos[:, joints] = out
    # Each joint aims at its heaviest child, past children at zero distance (they keep their rotation).
    aim = np.full(sk.n_joints, KEEP_LOCAL, np.int32)
    longest = lengths.max(0, initial=0.0)
    for k in range(joints.size):
        kids = np.flatnonzero(parents == k)
        if kids.size == 0:
            continue
        c = kids[np.argmax(subtree[kids])]
        while longest[c] <= _COINCIDENT:
            below = np.flatnonzero(parents == c)
            if below.size == 0:
                break
            c = below[np.argmax(subtree[below])]
        if longest[c] > _COINCIDENT:
            aim[joints[k]] = joints[c]
    return f.write_back(new_pos, aim, np.array(effectors), goal, tolerance, iterations)
