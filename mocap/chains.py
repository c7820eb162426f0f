"""Plain-array FABRIK entry point for single chains (for embedding and benchmarks)."""

from typing import NamedTuple

import numpy as np

from kernels import fabrik, fabrik_limits


class ChainSolution(NamedTuple):
    """positions: (B, n, 3) or (F, B, n, 3). iterations, residual: (B,) or (F, B): iterations
    used and the end effector's true distance to its target (unreachable: distance minus reach).
    twists: (B, n - 1) or (F, B, n - 1) radians with limits, each bone's turn about itself beyond
    the shortest swing from its start direction (a shoulder twisting to aim an elbow hinge), else
    None."""

    positions: np.ndarray
    iterations: np.ndarray
    residual: np.ndarray
    twists: np.ndarray = None


def _twist_range(twist_min_deg, twist_max_deg):
    if not -180 <= twist_min_deg <= twist_max_deg <= 180:
        raise ValueError(f"twist range must satisfy -180 <= min <= max <= 180, found [{twist_min_deg}, {twist_max_deg}]")
    return tuple(np.radians([twist_min_deg, twist_max_deg]))


class Limit(NamedTuple):
    """A joint limit for ``solve_chains`` (see ``kernels.fabrik_limits``): a kind and six radians
    (four for the swing, then the twist range about the bone)."""

    kind: int
    bounds: tuple

    @staticmethod
    def free(twist_min_deg=-180, twist_max_deg=180):
        """A ball joint: any direction, twist in the range."""
        return Limit(fabrik_limits.FREE, (0.0, 0.0, 0.0, 0.0) + _twist_range(twist_min_deg, twist_max_deg))

    @staticmethod
    def cone_deg(pos_x, pos_y, neg_x, neg_y, twist_min_deg=-180, twist_max_deg=180):
        """Irregular cone: the largest tilts from the neutral direction towards +x, +y, -x, -y,
        and the twist range about the bone (a two-axis joint such as a wrist: twist 0, 0)."""
        bounds = np.radians([pos_x, pos_y, neg_x, neg_y])
        if not ((bounds >= 0) & (bounds <= np.pi)).all():
            raise ValueError(f"cone angles must lie in [0, 180] degrees, found {[pos_x, pos_y, neg_x, neg_y]}")
        return Limit(fabrik_limits.CONE, tuple(bounds) + _twist_range(twist_min_deg, twist_max_deg))

    @staticmethod
    def hinge_deg(min_deg, max_deg):
        """Hinge about the frame's x axis, angle from the neutral direction in [min, max]; no twist."""
        if not -180 <= min_deg <= max_deg <= 180:
            raise ValueError(f"hinge range must satisfy -180 <= min <= max <= 180, found [{min_deg}, {max_deg}]")
        return Limit(fabrik_limits.HINGE, (np.radians(min_deg), np.radians(max_deg), 0.0, 0.0, 0.0, 0.0))


def neutral_frames(positions):
    """(B, n - 1, 3, 3) limit frames whose z is each bone's direction in ``positions`` (B, n, 3)
    and whose x is a fixed perpendicular of it: the start pose is every limit's centre."""
    positions = np.ascontiguousarray(positions, dtype=np.float64)
    frames = np.empty(positions.shape[:1] + (positions.shape[1] - 1, 3, 3))
    fabrik_limits.neutral_frames(frames, positions)
    return frames


def _check_finite(name, a, ok):
    if not ok:
        bad = np.argwhere(~np.isfinite(a))[0]
        raise ValueError(f"{name} must be finite; found {a[tuple(bad)]} at index {tuple(int(i) for i in bad)}")


def solve_chains(positions, targets, *, tolerance, max_iterations=50, min_change=0.0, poles=None, limits=None,
                 frames=None, limit_frames=None):
    """Solve chains with FABRIK.

    positions: (B, n, 3) start poses; joint 0 of each chain is its fixed base and the bone lengths
    are taken from these positions (they must be > 0). targets: (B, 3), one per chain, or
    (F, B, 3), a path of F targets per chain, each step warm-started from the previous solution.
    tolerance: end effector distance to the target that counts as reached, in the positions'
    units (> 0). max_iterations: cap per solve. min_change: an iteration improving the residual
    by less than this ends the solve (after one restart; see ``kernels.fabrik``).
    poles: optional points, shaped like ``targets``, that each solved chain's middle joint (the
    knee or elbow of a three-joint limb) turns towards, about its base-to-end axis.
    limits: n - 1 ``Limit`` (one per joint that starts a bone), with ``frames`` (B, n - 1, 3, 3)
    the bones' frames in the start pose (z along each bone; default ``neutral_frames(positions)``)
    and ``limit_frames`` (B, n - 1, 3, 3) the limits' frames, joint 0's in the world and each
    other's in its parent bone's frame (default: ``frames``, so that the start pose is every
    limit's centre); not with ``poles``. Every returned pose satisfies the limits (a start pose
    outside them is brought within first); along a path, each step's twists are still against the
    start pose's frames.
    Returns a ``ChainSolution``.
    """
    positions = np.ascontiguousarray(positions, dtype=np.float64)
    targets = np.ascontiguousarray(targets, dtype=np.float64)
    if positions.ndim != 3 or positions.shape[2] != 3 or positions.shape[1] < 2:
        raise ValueError(f"positions must have shape (B, n, 3) with n >= 2, found {positions.shape}")
    n_chains = positions.shape[0]
    if targets.shape not in ((n_chains, 3),) and not (targets.ndim == 3 and targets.shape[1:] == (n_chains, 3)):
        raise ValueError(f"targets must have shape ({n_chains}, 3) or (F, {n_chains}, 3), found {targets.shape}")
    if not tolerance > 0:
        raise ValueError(f"tolerance must be > 0, found {tolerance}")
    if int(max_iterations) != max_iterations or max_iterations < 1:
        raise ValueError(f"max_iterations must be a whole number >= 1, found {max_iterations}")
    _check_finite("targets", targets, np.isfinite(targets).all())
    lengths = np.empty(positions.shape[:2] - np.array([0, 1]))
    fabrik.bone_lengths(lengths, positions)
    _check_finite("positions", positions, np.isfinite(lengths).all())
    if not (lengths > 0).all():
        b, k = np.argwhere(~(lengths > 0))[0]
        raise ValueError(f"bone {k} of chain {b} has zero length (joints {k} and {k + 1} coincide)")
    args = (positions, lengths, targets, float(tolerance), int(max_iterations), float(min_change))
    if limits is not None:
        if poles is not None:
            raise ValueError("give either limits or poles, not both (turning to a pole could break a limit)")
        return _solve_limited(positions, lengths, targets, limits, frames, limit_frames, tolerance, max_iterations, min_change)
    if targets.ndim == 2:
        out = np.empty_like(positions)
        iterations = np.empty(n_chains, np.int64)
        residual = np.empty(n_chains)
        fabrik.solve_chains(out, iterations, residual, *args)
    else:
        out = np.empty((targets.shape[0],) + positions.shape)
        iterations = np.empty(targets.shape[:2], np.int64)
        residual = np.empty(targets.shape[:2])
        fabrik.follow_paths(out, iterations, residual, *args)
    if poles is not None:
        poles = np.ascontiguousarray(poles, dtype=np.float64)
        if poles.shape != targets.shape or not np.isfinite(poles).all():
            raise ValueError(f"poles must be finite and shaped like targets {targets.shape}, found {poles.shape}")
        fabrik.apply_poles(out.reshape(-1, *out.shape[-2:]), poles.reshape(-1, 3))
    return ChainSolution(out, iterations, residual)


def _frames_arg(name, frames, shape):
    frames = np.ascontiguousarray(frames, dtype=np.float64)
    if frames.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, found {frames.shape}")
    _check_finite(name, frames, np.isfinite(frames).all())
    if not np.allclose(frames @ np.swapaxes(frames, -1, -2), np.eye(3), atol=1e-9) or (np.linalg.det(frames) < 0).any():
        raise ValueError(f"{name} must be rotations (orthonormal, right-handed columns)")
    return frames


def _solve_limited(positions, lengths, targets, limits, frames, limit_frames, tolerance, max_iterations, min_change):
    n_bones = positions.shape[1] - 1
    if len(limits) != n_bones:
        raise ValueError(f"limits must give one Limit per bone ({n_bones}), found {len(limits)}")
    shape = positions.shape[:1] + (n_bones, 3, 3)
    if frames is None:
        frames = neutral_frames(positions)
    else:
        frames = _frames_arg("frames", frames, shape)
        along = np.einsum("bki,bki->bk", frames[..., 2], np.diff(positions, axis=1)) / lengths
        if not (along > 1 - 1e-9).all():
            b, k = np.argwhere(~(along > 1 - 1e-9))[0]
            raise ValueError(f"frames: the z axis of bone {k} of chain {b} is not along the bone")
    if limit_frames is None:
        limit_frames = np.empty_like(frames)
        fabrik_limits.centred_limits(limit_frames, frames)
    else:
        limit_frames = _frames_arg("limit_frames", limit_frames, shape)
    lim = fabrik_limits.limits_of(np.array([limit.kind for limit in limits]), np.array([limit.bounds for limit in limits]))
    paths = targets.reshape(-1, len(positions), 3)  # (F, B, 3); F = 1 for independent targets
    out = np.empty(paths.shape[:1] + positions.shape)
    twists = np.empty(paths.shape[:1] + lengths.shape)
    iterations = np.empty(paths.shape[:2], np.int64)
    residual = np.empty(paths.shape[:2])
    fabrik_limits.solve_chains_limited(out, twists, iterations, residual, positions, lengths, frames, limit_frames, lim,
                                       paths, float(tolerance), int(max_iterations), float(min_change))
    if targets.ndim == 2:
        out, twists, iterations, residual = out[0], twists[0], iterations[0], residual[0]
    return ChainSolution(out, iterations, residual, twists)
