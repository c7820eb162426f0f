"""Re-pose a clip with FABRIK: move an end effector along targets, write the rotations back.

``solve_chain`` is the per-``Motion`` entry point over the kernels: a chain chosen by joint names,
a target per frame, a frame range solved in one call, a new ``Motion`` back (joints off the
chain and frames outside the range bit-identical) and a per-frame record.
"""

from typing import NamedTuple

import numpy as np

from kernels.pose import positions_to_rotations, quats_to_euler_continuous
from mocap.chains import solve_chains


class IKReport(NamedTuple):
    """Per solved frame: frames (N,) indices, iterations (N,), residual (N,) end effector
    distance to its target in the skeleton's units, reached (N,) bool (residual <= tolerance)."""

    frames: np.ndarray
    iterations: np.ndarray
    residual: np.ndarray
    reached: np.ndarray


def chain_joints(skeleton, base, effector):
    """Joint indices from ``base`` down to ``effector`` (names or indices), base first."""
    b = skeleton.index(base) if isinstance(base, str) else int(base)
    e = skeleton.index(effector) if isinstance(effector, str) else int(effector)
    path = [e]
    while path[-1] != b:
        if path[-1] < 0:
            raise ValueError(f"{skeleton.names[b]!r} is not an ancestor of {skeleton.names[e]!r}")
        path.append(int(skeleton.parents[path[-1]]))
    if len(path) < 2:
        raise ValueError("a chain needs at least two joints (base and effector differ)")
    return np.array(path[::-1])


def solve_chain(motion, effector, base, targets, *, frames=None, tolerance=None, max_iterations=50):
    """Move ``effector`` onto ``targets`` by re-posing the joints from ``base`` (fixed) down to it.

    targets: (3,) one world point, or (N, 3) one per frame of ``frames`` (a slice, default all).
    Each frame starts from its captured pose, so the edit keeps the capture's style; bones keep
    their twist (see ``kernels.pose``). tolerance: in the skeleton's units (default 1e-4 of the
    chain's reach). Joints of the chain with zero-length bones (CMU's LHipJoint) move rigidly
    with their parent. The chain's joints must each have three rotation channels.
    Returns ``(Motion, IKReport)``.
    """
    sk = motion.skeleton
    chain = chain_joints(sk, base, effector)
    index = np.arange(motion.n_frames)[frames if frames is not None else slice(None)]
    if index.size == 0:
        raise ValueError("no frames to solve")
    targets = np.asarray(targets, np.float64)
    targets = np.broadcast_to(targets, (index.size, 3)) if targets.shape == (3,) else targets
    if targets.shape != (index.size, 3):
        raise ValueError(f"targets must have shape (3,) or ({index.size}, 3), found {targets.shape}")
    movable = chain[:-1]
    short = [sk.names[j] for j in movable if (sk.rot_cols[j] < 0).any()]
    if short:
        raise ValueError(f"joints {short} have fewer than three rotation channels and cannot be re-posed")
    clip = motion.with_channels(motion.channels[index])
    pose = clip.fk()
    src_pos = pose.positions
    # Points of the chain: drop joints that coincide with the previous point (zero-length bones).
    offsets = np.linalg.norm(src_pos[:, chain[1:]] - src_pos[:, chain[:-1]], axis=2).max(0)
    points = chain[np.concatenate([[True], offsets > 1e-9])]
    if points.size < 2:
        raise ValueError(f"the chain {sk.names[chain[0]]!r} to {sk.names[chain[-1]]!r} has no length")
    reach = np.linalg.norm(np.diff(src_pos[:, points], axis=1), axis=2).sum(1).max()
    tolerance = 1e-4 * reach if tolerance is None else tolerance
    sol = solve_chains(src_pos[:, points], targets, tolerance=tolerance, max_iterations=max_iterations)
    new_pos = src_pos.copy()
    new_pos[:, points] = sol.positions
    aim = np.full(sk.n_joints, -1, np.int32)
    aim[points[:-1]] = points[1:]
    world = np.empty_like(pose.rotations)
    local = np.empty_like(pose.rotations)
    positions_to_rotations(world, local, pose.rotations, clip.local_rotations, src_pos, new_pos, sk.parents, aim)
    changed = points[:-1]
    angles = np.empty((index.size, changed.size, 3))
    reference = clip.euler_angles[0, changed]
    quats_to_euler_continuous(angles, np.ascontiguousarray(local[:, changed]), np.ascontiguousarray(sk.rot_axes[changed]),
                              np.ascontiguousarray(reference))
    channels = motion.channels.copy()
    channels[index[:, None, None], sk.rot_cols[changed][None]] = np.rad2deg(angles)
    report = IKReport(index, sol.iterations, sol.residual, sol.residual <= tolerance)
    return motion.with_channels(channels), report
