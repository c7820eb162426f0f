"""Linear-blend skinning: joint matrices, up to four weighted joints per vertex, and weights for
a mesh that comes without any (by its distance to the bones).

A skinned vertex ``p`` (stored in the bind pose) is drawn at ``sum_i w_i M_i B_i^-1 p``: ``M_i``
its joint's world matrix in the frame drawn, ``B_i`` the same joint's in the bind pose.
"""

import numpy as np

from mocap.rotations import quat_to_matrix

INFLUENCES = 4  # joints per vertex, as glTF's JOINTS_0 / WEIGHTS_0 and the renderer's shader
CHUNK = 65536  # vertices per pass of the distance weights: (CHUNK, bones) distances in memory


def joint_matrices(positions, rotations):
    """(..., J, 4, 4) world matrices of joints from positions (..., J, 3) and quaternions
    (..., J, 4) (w, x, y, z)."""
    m = np.zeros(positions.shape[:-1] + (4, 4))
    m[..., :3, :3] = quat_to_matrix(rotations)
    m[..., :3, 3], m[..., 3, 3] = positions, 1.0
    return m


def strongest(joints, weights):
    """``(joints (N, 4) int32, weights (N, 4) float32)``: of the weights (N, P) over ``joints``
    (P,), the four largest of each row, summing to 1 (unused places: joint 0, weight 0)."""
    joints = np.asarray(joints)
    if weights.shape[1] < INFLUENCES:
        weights = np.hstack([weights, np.zeros((len(weights), INFLUENCES - weights.shape[1]))])
        joints = np.concatenate([joints, np.zeros(INFLUENCES - len(joints), joints.dtype)])
    keep = np.argsort(-weights, axis=1, kind="stable")[:, :INFLUENCES]
    w = np.take_along_axis(weights, keep, axis=1)
    w /= w.sum(1, keepdims=True)
    j = np.where(w > 0, joints[keep], 0)
    return j.astype(np.int32), w.astype(np.float32)


def skin(points, joints, weights, matrices):
    """(N, 3) points (N, 3) moved by the blend of their joints' (N, 4) ``matrices`` (J, 4, 4)
    with ``weights`` (N, 4)."""
    m = np.einsum("nk,nkij->nij", weights, matrices[joints])
    return np.einsum("nij,nj->ni", m[:, :3, :3], points) + m[:, :3, 3]


def distance_weights(points, starts, ends, owners):
    """``(joints (N, 4), weights (N, 4))`` of points (N, 3) by their distance to the bones, the
    segments ``starts``-``ends`` (B, 3) each moved by the joint ``owners[b]``: a joint's
    distance is its nearest bone's, d_min the nearest joint's, and its weight falls smoothly
    from 1 at d_min to 0 at 1.5 d_min + a 200th of the bones' extent (a point on the arm's
    middle is the arm's alone; one beside the elbow, within about 1.4 times the arm's thickness
    of it, is shared by the arm and the forearm)."""
    owners = np.asarray(owners)
    joints = np.unique(owners)
    column = np.searchsorted(joints, owners)
    axis = ends - starts
    length2 = np.maximum((axis * axis).sum(1), 1e-24)
    reach = 0.01 * np.ptp(np.concatenate([starts, ends]), axis=0).max()
    out_j, out_w = np.empty((len(points), INFLUENCES), np.int32), np.empty((len(points), INFLUENCES), np.float32)
    for a in range(0, len(points), CHUNK):
        p = points[a:a + CHUNK, None, :] - starts[None]
        t = np.clip((p * axis[None]).sum(2) / length2, 0.0, 1.0)
        d = np.linalg.norm(p - t[..., None] * axis[None], axis=2)  # (n, B)
        per_joint = np.full((len(d), len(joints)), np.inf)
        for b in range(len(owners)):
            per_joint[:, column[b]] = np.minimum(per_joint[:, column[b]], d[:, b])
        nearest = per_joint.min(1, keepdims=True)
        x = np.clip((per_joint - nearest) / (0.5 * (nearest + reach)), 0.0, 1.0)
        out_j[a:a + CHUNK], out_w[a:a + CHUNK] = strongest(joints, 1 - x * x * (3 - 2 * x))
    return out_j, out_w
