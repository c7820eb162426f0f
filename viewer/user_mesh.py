"""A user's mesh (OBJ, glTF/GLB, or anything else trimesh reads) bound to a clip's skeleton.

A glTF/GLB that carries a skin (JOINTS_0 / WEIGHTS_0 and inverse bind matrices) whose joint
nodes are named as the skeleton's joints is used as it is: its weights, and its bind pose (each
joint's world matrix the inverse of its inverse bind matrix), its joints' frames taken to be the
skeleton's (as in a GLB ``mocap export`` wrote). Any other mesh is expected in the skeleton's
rest pose (every rotation channel zero, the root at its OFFSET; see ``rest_channels``) and in
the clip's units, as a character exported with its BVH is, and each vertex gets up to four
joints weighted by its distance to their bones (``viewer.skinning.distance_weights``): smooth
across the joints instead of cracking at them.
"""

from pathlib import Path

import numpy as np

from .mesh import Mesh, carried_joints, sampled_pose, vertex_normals
from .skinning import distance_weights, joint_matrices

SKIN = (0.85, 0.62, 0.45)
COMPONENTS = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}
WIDTHS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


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
    """The mesh at ``path`` bound to ``motion``'s skeleton (a ``viewer.mesh.Mesh``): a skinned
    glTF's own skin, or weights by distance to the bones of the rest pose (joints moved by
    position channels, not carried by a bone, move none). ``color``: where the file has none."""
    if Path(path).suffix.lower() in (".glb", ".gltf") and Path(path).is_file():
        skinned = read_skinned(path, motion.skeleton, color)
        if skinned is not None:
            return skinned
    vertices, normals, faces, colors = read_mesh(path)
    parents = motion.skeleton.parents
    carried = carried_joints(parents, sampled_pose(motion).positions)
    rest = motion.with_channels(rest_channels(motion, carried)).fk()
    positions, rotations = rest.positions[0], rest.rotations[0]
    children = np.flatnonzero(carried & (np.linalg.norm(positions - positions[np.maximum(parents, 0)], axis=1) > 0))
    if children.size == 0:
        raise ValueError(f"{path}: the skeleton has no bone to bind the mesh to")
    joints, weights = distance_weights(vertices, positions[parents[children]], positions[children], parents[children])
    colors = np.tile(np.asarray(color, np.float64), (len(vertices), 1)) if colors is None else colors
    return Mesh(vertices.astype(np.float32), normals.astype(np.float32), joints, weights, colors.astype(np.float32), faces,
                joint_matrices(positions, rotations))


def read_skinned(path, skeleton, color=SKIN):
    """The skinned meshes of the glTF/GLB at ``path`` (those of its first skin) as a ``Mesh`` on
    ``skeleton``'s joints, or None where it has no skin; ``ValueError`` where the skin moves
    vertices by joints the skeleton does not have."""
    from pygltflib import GLTF2, BufferFormat

    try:
        gltf = GLTF2().load(str(path))
    except Exception as e:  # pygltflib raises many kinds for files it cannot parse
        raise ValueError(f"{path}: not a glTF file pygltflib can read ({type(e).__name__}: {e})") from None
    users = [n for n in gltf.nodes if n.mesh is not None and n.skin is not None]
    if not users:
        return None
    gltf.convert_buffers(BufferFormat.BINARYBLOB)
    blob = gltf.binary_blob()
    skin = gltf.skins[users[0].skin]
    names = [gltf.nodes[k].name for k in skin.joints]
    inverse_bind = np.tile(np.eye(4), (len(names), 1, 1)) if skin.inverseBindMatrices is None else \
        _accessor(gltf, blob, skin.inverseBindMatrices).reshape(-1, 4, 4).transpose(0, 2, 1)  # column-major
    pieces, count = [], 0
    for node in (n for n in users if n.skin == users[0].skin):
        for prim in gltf.meshes[node.mesh].primitives:
            if prim.mode not in (None, 4) or prim.attributes.JOINTS_0 is None or prim.attributes.WEIGHTS_0 is None:
                raise ValueError(f"{path}: a skinned primitive that is not triangles with JOINTS_0 and WEIGHTS_0")
            at = lambda k: _accessor(gltf, blob, k)  # noqa: E731
            p = at(prim.attributes.POSITION)
            faces = at(prim.indices).reshape(-1, 3) if prim.indices is not None else np.arange(len(p)).reshape(-1, 3)
            n = at(prim.attributes.NORMAL) if prim.attributes.NORMAL is not None else vertex_normals(p, faces.astype(np.int64))
            base = gltf.materials[prim.material].pbrMetallicRoughness if prim.material is not None else None
            tint = base.baseColorFactor[:3] if base is not None and base.baseColorFactor else color
            pieces.append((p, n, at(prim.attributes.JOINTS_0).astype(np.int64), at(prim.attributes.WEIGHTS_0),
                           np.tile(np.asarray(tint, np.float64), (len(p), 1)), faces.astype(np.int64) + count))
            count += len(p)
    positions, normals, joints, weights, colors, faces = (np.concatenate(c) for c in zip(*pieces))
    used = np.unique(joints[weights > 0])
    strangers = [str(names[k]) for k in used if names[k] not in skeleton._index]
    if strangers:
        raise ValueError(f"{path}: its skin moves vertices by joints the skeleton does not have ({', '.join(strangers[:5])}"
                         f"{', ...' if len(strangers) > 5 else ''}); name them as the skeleton's joints")
    to_skeleton = np.array([skeleton._index.get(name, 0) for name in names])
    bind = np.tile(np.eye(4), (skeleton.n_joints, 1, 1))
    bind[to_skeleton[used]] = np.linalg.inv(inverse_bind[used])
    weights = weights / np.maximum(weights.sum(1, keepdims=True), 1e-12)
    joints = np.where(weights > 0, to_skeleton[joints], 0)
    return Mesh(positions.astype(np.float32), normals.astype(np.float32), joints.astype(np.int32), weights.astype(np.float32),
                colors.astype(np.float32), faces.astype(np.uint32), bind)


def _accessor(gltf, blob, k):
    """(count, width) float64 of accessor ``k`` (normalised integers scaled into [0, 1] or [-1, 1])."""
    a = gltf.accessors[k]
    if a.sparse is not None or a.bufferView is None:
        raise ValueError("sparse or empty glTF accessors are not read")
    dtype, width = np.dtype(COMPONENTS[a.componentType]), WIDTHS[a.type]
    view = gltf.bufferViews[a.bufferView]
    rows = np.ndarray((a.count, width), dtype, buffer=blob, offset=(view.byteOffset or 0) + (a.byteOffset or 0),
                      strides=(view.byteStride or dtype.itemsize * width, dtype.itemsize)).astype(np.float64)
    if a.normalized and dtype.kind in "iu":
        rows = np.maximum(rows / np.iinfo(dtype).max, -1.0)
    return rows
