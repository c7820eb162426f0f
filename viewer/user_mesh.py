"""A user's mesh (OBJ, glTF/GLB, or anything else trimesh reads) bound to a clip's skeleton.

The mesh is expected in the skeleton's rest pose (every rotation channel zero, the root at its
OFFSET; see ``rest_channels``) and in the clip's units, as a character exported with its BVH
is. Each vertex is bound rigidly to the bone nearest to it (the segment from a joint to its child), that is to the joint
the bone hangs from, and stored in that joint's frame like the generated body (``viewer.mesh``).
"""

from pathlib import Path

import numpy as np

from mocap.rotations import quat_to_matrix
from viewer.mesh import Mesh, carried_joints

SKIN = (0.85, 0.62, 0.45)
CHUNK = 65536  # vertices per nearest-bone pass: (CHUNK, bones) distances in memory


def read_mesh(path):
    """(vertices (V, 3), normals (V, 3), faces (T, 3), colors (V, 3) in [0, 1] or None) of the
    file at ``path``; a scene of several meshes is joined into one."""
    import trimesh

    if not Path(path).is_file():
        raise ValueError(f"{path}: no such file")
    try:
        mesh = trimesh.load(str(path), force="mesh", process=False)
    except Exception as e:  # trimesh raises many kinds for files it cannot parse
        raise ValueError(f"{path}: not a mesh trimesh can read ({type(e).__name__}: {e})") from None
    faces = np.asarray(getattr(mesh, "faces", np.empty((0, 3))))
    if faces.size == 0:
        raise ValueError(f"{path}: the file holds no triangles")
    vertices = np.asarray(mesh.vertices, np.float64)
    if not np.isfinite(vertices).all():
        raise ValueError(f"{path}: the file has vertices that are not finite numbers")
    colors = None
    visual = getattr(mesh, "visual", None)
    if visual is not None and getattr(visual, "kind", None) == "vertex":
        colors = np.asarray(visual.vertex_colors, np.float64)[:, :3] / 255.0
    return vertices, np.asarray(mesh.vertex_normals, np.float64), faces.astype(np.uint32), colors


def nearest_bones(points, starts, ends):
    """(P,) index of the segment ``starts[b]``-``ends[b]`` (B, 3) nearest each point (P, 3)."""
    axis = ends - starts
    length2 = np.maximum((axis * axis).sum(1), 1e-24)
    out = np.empty(len(points), np.int64)
    for a in range(0, len(points), CHUNK):
        p = points[a:a + CHUNK, None, :] - starts[None]
        t = np.clip((p * axis[None]).sum(2) / length2, 0.0, 1.0)
        d = p - t[..., None] * axis[None]
        out[a:a + CHUNK] = np.argmin((d * d).sum(2), axis=1)
    return out


def rest_channels(motion, carried):
    """(1, C) the rest pose's frame row: rotations zero; the position channels of joints a bone
    carries (``carried`` (J,) bool; Bandai's, all 6-channel) keep their first frame's values, the
    bones' lengths, and the others (roots, joints that travel) take their OFFSETs."""
    sk = motion.skeleton
    row = np.zeros((1, motion.channels.shape[1]))
    has = sk.pos_cols >= 0
    row[0, sk.pos_cols[has]] = np.where(carried[:, None], motion.channels[0, np.maximum(sk.pos_cols, 0)], sk.offsets)[has]
    return row


def bound_mesh(path, motion, color=SKIN):
    """The mesh at ``path`` bound to ``motion``'s bones (a ``viewer.mesh.Mesh``); joints moved by
    position channels (not carried by a bone) get no vertices. ``color``: used where the file
    has no vertex colours."""
    vertices, normals, faces, colors = read_mesh(path)
    parents = motion.skeleton.parents
    sample = np.unique(np.linspace(0, motion.n_frames - 1, min(motion.n_frames, 200)).astype(int))  # enough to see a joint move
    carried = carried_joints(parents, motion.fk(sample).positions)
    rest = motion.with_channels(rest_channels(motion, carried)).fk()
    positions, rotations = rest.positions[0], rest.rotations[0]
    children = np.flatnonzero(carried & (np.linalg.norm(positions - positions[np.maximum(parents, 0)], axis=1) > 0))
    if children.size == 0:
        raise ValueError(f"{path}: the skeleton has no bone to bind the mesh to")
    joints = parents[children][nearest_bones(vertices, positions[parents[children]], positions[children])]
    to_local = quat_to_matrix(rotations[joints]).transpose(0, 2, 1)  # world to the joint's frame
    local = np.einsum("vij,vj->vi", to_local, vertices - positions[joints])
    local_normals = np.einsum("vij,vj->vi", to_local, normals)
    colors = np.tile(np.asarray(color, np.float64), (len(vertices), 1)) if colors is None else colors
    return Mesh(local.astype(np.float32), local_normals.astype(np.float32), joints.astype(np.int32), colors.astype(np.float32),
                faces)
