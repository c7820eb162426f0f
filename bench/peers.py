"""The peers measured beside fabrik-mocap, behind one call each, plus a numpy-vectorised FK."""

import numpy as np


def read_pybvh(path):
    import pybvh

    return pybvh.read_bvh_file(path)


def read_bvhio(path):
    import bvhio

    return bvhio.readAsBvh(str(path))


def read_bvh(path):
    import bvh

    with open(path) as f:
        return bvh.Bvh(f.read())


def frames_of(peer, result):
    """Frame count a peer read (to check its result after timing)."""
    return {"pybvh": lambda r: r.frame_count, "bvhio": lambda r: r.FrameCount, "bvh": lambda r: r.nframes}[peer](result)


def _axis_matrices(axis, angles):
    """(F, 3, 3) rotations about coordinate ``axis`` by ``angles`` (F,) radians."""
    c, s = np.cos(angles), np.sin(angles)
    m = np.zeros(angles.shape + (3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    m[:, axis, axis] = 1.0
    m[:, i, i] = c
    m[:, j, j] = c
    m[:, i, j] = -s
    m[:, j, i] = s
    return m


def numpy_fk(motion):
    """Straight numpy FK: a Python loop over joints, arrays over frames. Returns (F, J, 3)."""
    sk = motion.skeleton
    n = motion.n_frames
    local = motion.local_translations
    pos = np.empty((n, sk.n_joints, 3))
    rot = np.empty((n, sk.n_joints, 3, 3))
    for j in range(sk.n_joints):
        r = np.broadcast_to(np.eye(3), (n, 3, 3))
        for col, axis in zip(sk.rot_cols[j], sk.rot_axes[j]):
            if col >= 0:
                r = r @ _axis_matrices(axis, np.deg2rad(motion.channels[:, col]))
        p = sk.parents[j]
        if p < 0:
            rot[:, j], pos[:, j] = r, local[:, j]
        else:
            rot[:, j] = rot[:, p] @ r
            pos[:, j] = pos[:, p] + np.einsum("fij,fj->fi", rot[:, p], local[:, j])
    return pos
