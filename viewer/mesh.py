"""A body mesh for any skeleton: one capsule per bone, rigidly bound to the bone's parent joint.

Vertices are in each joint's own frame (the frame ``mocap`` FK rotates and places), so a frame
is drawn by uploading the joints' world matrices; nothing here computes kinematics. A capsule
of ``s`` sides and ``r`` rings per cap has ``4 s r`` triangles; ``body_mesh`` spreads the sides
over the bones so that a requested total is met to within ``4 r`` triangles.
"""

from typing import NamedTuple

import numpy as np


class Mesh(NamedTuple):
    """positions, normals: (V, 3) float32 in the bound joint's frame; joints: (V,) int32 the
    joint each vertex moves with; colors: (V, 3) float32; indices: (T, 3) uint32."""

    positions: np.ndarray
    normals: np.ndarray
    joints: np.ndarray
    colors: np.ndarray
    indices: np.ndarray

    @property
    def triangles(self):
        return len(self.indices)


def capsule(a, b, radius, sides, rings):
    """(positions, normals, indices) of a capsule around the segment ``a`` to ``b`` (3,):
    ``4 * sides * rings`` triangles."""
    axis = b - a
    length = np.linalg.norm(axis)
    z = axis / length if length > 0 else np.array([0.0, 1.0, 0.0])
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    # latitude rows from the pole at a (-pi/2) to the pole at b (+pi/2): rings per cap, the
    # equator row doubled (one at each end of the cylinder)
    lat = np.concatenate([np.linspace(-np.pi / 2, 0, rings + 1), np.linspace(0, np.pi / 2, rings + 1)])
    ends = np.concatenate([np.zeros(rings + 1), np.ones(rings + 1)])
    lon = np.linspace(0, 2 * np.pi, sides, endpoint=False)
    c, s = np.cos(lat)[:, None], np.sin(lat)[:, None]
    normal = (c[..., None] * (np.cos(lon)[None, :, None] * x + np.sin(lon)[None, :, None] * y) + s[..., None] * z)
    centre = a + ends[:, None] * axis
    pos = centre[:, None, :] + radius * normal
    rows = len(lat)
    idx = np.arange(rows * sides).reshape(rows, sides)
    tris = []  # counter-clockwise seen from outside
    for i in range(rows - 1):
        if i == 0 or i == rows - 2:  # the pole rows collapse to a point: one triangle per side
            pole_first = i == 0
            for k in range(sides):
                k1 = (k + 1) % sides
                tris.append((idx[i, k], idx[i + 1, k1], idx[i + 1, k]) if pole_first else (idx[i, k], idx[i, k1], idx[i + 1, k]))
            continue
        for k in range(sides):
            k1 = (k + 1) % sides
            tris.append((idx[i, k], idx[i + 1, k1], idx[i + 1, k]))
            tris.append((idx[i, k], idx[i, k1], idx[i + 1, k1]))
    return pos.reshape(-1, 3), normal.reshape(-1, 3), np.array(tris, np.uint32)


def _sides(weights, total_sides):
    """Integer sides >= 3 per bone, proportional to ``weights``, summing to ``total_sides``."""
    raw = np.maximum(weights / weights.sum() * total_sides, 3.0)
    sides = np.maximum(np.floor(raw).astype(int), 3)
    order = np.argsort(-(raw - sides))
    k = 0
    while sides.sum() < total_sides:
        sides[order[k % len(order)]] += 1
        k += 1
    return sides


def body_mesh(bones, triangles=10_000, thickness=0.22, color=(0.85, 0.62, 0.45)):
    """The body of ``bones`` ``[(joint, local offset (3,), length)]`` (each bone from ``joint``'s
    origin to the offset, in that joint's frame) in about ``triangles`` triangles; capsules of
    radius ``thickness`` times the median bone's length (less for short bones: fingers)."""
    bones = [b for b in bones if b[2] > 1e-9]
    if not bones:
        raise ValueError("no bone with a length to draw")
    count = len(bones)
    rings = max(2, int(round(np.sqrt(triangles / (8.0 * count)))))
    total_sides = max(3 * count, int(round(triangles / (4.0 * rings))))
    lengths = np.array([b[2] for b in bones])
    sides = _sides(np.sqrt(lengths), total_sides)
    scale = np.median(lengths)
    parts, offset = [], 0
    for (joint, tip, length), s in zip(bones, sides):
        radius = min(thickness * scale, 0.5 * length + 0.05 * scale)
        pos, nrm, tri = capsule(np.zeros(3), np.asarray(tip, float), radius, int(s), rings)
        parts.append((pos, nrm, np.full(len(pos), joint), tri + offset))
        offset += len(pos)
    positions = np.concatenate([p[0] for p in parts]).astype(np.float32)
    return Mesh(positions, np.concatenate([p[1] for p in parts]).astype(np.float32),
                np.concatenate([p[2] for p in parts]).astype(np.int32),
                np.tile(np.asarray(color, np.float32), (len(positions), 1)), np.concatenate([p[3] for p in parts]))


def box_mesh(lo, hi, color):
    """An axis-aligned box (12 triangles), vertices bound to no joint (-1)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    faces = []
    for axis in range(3):
        for side in (0, 1):
            n = np.zeros(3)
            n[axis] = 1.0 if side else -1.0
            u, v = [a for a in range(3) if a != axis]
            corners = []
            turns = ((0, 0), (1, 0), (1, 1), (0, 1))  # counter-clockwise seen from outside
            for cu, cv in turns if (side == 1) == ((v - u) % 3 == 1) else turns[::-1]:
                p = np.where(np.arange(3) == axis, hi if side else lo, 0.0)
                p[u] = hi[u] if cu else lo[u]
                p[v] = hi[v] if cv else lo[v]
                corners.append(p)
            faces.append((np.array(corners), n))
    pos = np.concatenate([f[0] for f in faces])
    nrm = np.repeat([f[1] for f in faces], 4, axis=0)
    tri = np.concatenate([[[4 * k, 4 * k + 1, 4 * k + 2], [4 * k, 4 * k + 2, 4 * k + 3]] for k in range(6)])
    return Mesh(pos.astype(np.float32), nrm.astype(np.float32), np.full(len(pos), -1, np.int32),
                np.tile(np.asarray(color, np.float32), (len(pos), 1)), tri.astype(np.uint32))


def floor_mesh(height, slope, half, color):
    """The floor plane ``y = height + slope[0] x + slope[1] z`` over ``[-half, half]`` in x and z
    (2 triangles facing up), bound to no joint."""
    x, z = np.array([-half, half, half, -half]), np.array([-half, -half, half, half])
    pos = np.stack([x, height + slope[0] * x + slope[1] * z, z], axis=1)
    normal = np.array([-slope[0], 1.0, -slope[1]]) / np.sqrt(1.0 + slope[0] ** 2 + slope[1] ** 2)
    return Mesh(pos.astype(np.float32), np.tile(normal, (4, 1)).astype(np.float32), np.full(4, -1, np.int32),
                np.tile(np.asarray(color, np.float32), (4, 1)), np.array([[0, 2, 1], [0, 3, 2]], np.uint32))


def merge(meshes):
    """One mesh of several."""
    offset, tris = 0, []
    for m in meshes:
        tris.append(m.indices + offset)
        offset += len(m.positions)
    return Mesh(*(np.concatenate([getattr(m, f) for m in meshes]) for f in ("positions", "normals", "joints", "colors")),
                np.concatenate(tris))


def carried_joints(parents, positions):
    """(J,) bool: joints a bone carries, at a fixed distance from their parent over the frames
    (positions (N, J, 3)); roots are not."""
    spans = np.linalg.norm(positions - positions[:, np.maximum(parents, 0)], axis=2)
    return (np.ptp(spans, axis=0) <= 1e-6 * np.maximum(spans.max(0), 1e-12)) & (np.asarray(parents) >= 0)


def body_bounds(parents, positions):
    """``(carried, extent, floor)`` of a body over frames (positions (N, J, 3)): the joints bones
    carry (J,) bool (``carried_joints``), the largest side of the box they sweep, and the height
    under it (2nd percentile over frames of the lowest joint)."""
    carried = carried_joints(parents, positions)
    extent = float(np.ptp(positions[:, carried].reshape(-1, 3), axis=0).max())
    return carried, extent, float(np.percentile(positions[..., 1].min(1), 2))


def skeleton_bones(parents, positions, rotations):
    """``[(parent joint, offset (3,) in the parent's frame, length)]`` of every bone, from FK over
    frames: positions (N, J, 3), rotations (N, J, 4) as ``mocap`` computes them, offsets taken
    from the first. A joint whose distance to its parent changes over the frames is moved by
    position channels, not carried by a bone (Bandai's character travelling from its root at
    the origin), and gets none."""
    rigid = carried_joints(parents, positions)
    positions, rotations = positions[0], rotations[0]
    out = []
    for j, p in enumerate(parents):
        if p < 0 or not rigid[j]:
            continue
        w, x, y, z = rotations[p]
        d = positions[j] - positions[p]
        # rotate d by the inverse of the parent's rotation
        u = -np.array([x, y, z])
        t = 2.0 * np.cross(u, d)
        local = d + w * t + np.cross(u, t)
        out.append((int(p), local, float(np.linalg.norm(d))))
    return out
