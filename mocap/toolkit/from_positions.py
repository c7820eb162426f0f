"""Joint positions (F, J, 3) to a BVH clip with rotations: ``from_positions``.

The layout is a skeleton: HumanML3D's 22 joints with SMPL's parents (``humanml3d``), or any
BVH's (a template). Bone lengths are the data's (each bone's median over frames); where a joint
has two children on either side (the hips at the pelvis, the collars at the chest) their line
gives its twist, and every other joint turns its bone the shortest way from its parent's frame,
so no bone spins about itself (``mocap.kernels.from_positions``). The children of such a joint
are placed as the data has them about it (the median over frames), so a rigid skeleton's
positions come back as they were. A joint other than the root with position channels (Bandai's
all have them) takes its place in its parent's frame in them, every frame, so its positions come
back exactly; one whose distance from its parent varies (``FREE``: Bandai's Hips, travelling
under a ``joint_Root`` that stays at the origin) is not aimed at: its parent does not turn to
follow it.
"""

import warnings

import numpy as np

HUMANML3D = ("pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2", "left_ankle", "right_ankle",
             "spine3", "left_foot", "right_foot", "neck", "left_collar", "right_collar", "head", "left_shoulder",
             "right_shoulder", "left_elbow", "right_elbow", "left_wrist", "right_wrist")
SMPL_PARENTS = (-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19)
# the rest pose (a T-pose: X the body's left, Y up, Z forward): each joint's direction from its parent
_LEFT, _UP, _DOWN, _FORWARD = (1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1)
_RIGHT = (-1, 0, 0)
REST = (None, _LEFT, _RIGHT, _UP, _DOWN, _DOWN, _UP, _DOWN, _DOWN, _UP, _FORWARD, _FORWARD, _UP, _LEFT, _RIGHT, _UP,
        _LEFT, _RIGHT, _LEFT, _RIGHT, _LEFT, _RIGHT)
TIP = 0.5  # a leaf's End Site, on from it along its bone: this share of the bone
ORDER = "ZXY"  # every joint's rotation channels: the middle turn about the body's left, which rarely nears 90 degrees
UPRIGHT = {"y": np.eye(3), "z": np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])}  # the rest pose's axes onto the world's
HUMANML3D_FPS = 20.0
TINY = 1e-9  # of the longest bone: a bone this short has no direction
FREE = 0.1  # of its median: a joint with position channels whose distance from its parent varies this much travels


def humanml3d(up="y"):
    """HumanML3D's skeleton (``HUMANML3D`` joints, SMPL's parents), in BVH file order (depth
    first), standing in a T-pose along ``up`` (``"y"``: facing +Z; ``"z"``: facing -Y; the body's
    left +X), bones of unit length (``from_positions`` gives them the data's)."""
    from mocap.bvh_reader import parse

    turn = UPRIGHT[up]
    lines = ["HIERARCHY"]

    def node(j, depth):
        pad = "\t" * depth
        offset = np.zeros(3) if REST[j] is None else turn @ REST[j]
        kind = "ROOT" if j == 0 else "JOINT"
        channels = "6 Xposition Yposition Zposition" if j == 0 else "3"
        lines.extend([f"{pad}{kind} {HUMANML3D[j]}", pad + "{", f"{pad}\tOFFSET {' '.join(map(repr, offset.tolist()))}",
                      f"{pad}\tCHANNELS {channels} {' '.join(a + 'rotation' for a in ORDER)}"])
        children = [c for c, p in enumerate(SMPL_PARENTS) if p == j]
        for c in children:
            node(c, depth + 1)
        if not children:
            tip = TIP * offset
            lines.extend([f"{pad}\tEnd Site", pad + "\t{", f"{pad}\t\tOFFSET {' '.join(map(repr, tip.tolist()))}", pad + "\t}"])
        lines.append(pad + "}")

    node(0, 0)
    return parse(("\n".join(lines) + f"\nMOTION\nFrames: 0\nFrame Time: {1 / HUMANML3D_FPS!r}\n").encode()).skeleton


def check_layout(skeleton):
    """``ValueError`` unless ``skeleton`` can carry positions: one ROOT with three position
    channels, every joint with a child three rotation channels."""
    sk = skeleton
    if (sk.parents < 0).sum() != 1:
        raise ValueError(f"a skeleton for positions needs one ROOT, found {int((sk.parents < 0).sum())}")
    if (sk.pos_cols[0] < 0).any():
        raise ValueError(f"the root {sk.names[0]!r} needs Xposition, Yposition and Zposition channels to carry the positions")
    has_child = np.zeros(sk.n_joints, bool)
    has_child[sk.parents[~sk.end_site & (sk.parents >= 0)]] = True
    short = [sk.names[j] for j in np.flatnonzero(has_child & (sk.rot_cols[:, 2] < 0))]
    if short:
        raise ValueError(f"joints with children need three rotation channels; {', '.join(short[:5])} "
                         f"{'has' if len(short) == 1 else 'have'} fewer")


def joint_names(skeleton=None):
    """The joints positions are given for, in their order: ``HUMANML3D`` for None, else the
    template ``skeleton``'s joints (End Sites not counted) in its file order."""
    return HUMANML3D if skeleton is None else tuple(n for n, e in zip(skeleton.names, skeleton.end_site) if not e)


def check_positions(positions, names, layout):
    """``positions`` as (F, J, 3) float64, or ``ValueError`` in one line: J = len(``names``) (the
    joints of ``layout``, a name for messages), at least one frame, real numbers, each finite and
    within the BVH reader's ``+-LIMIT``."""
    from mocap.bvh_reader import LIMIT

    data = np.asarray(positions)
    if data.dtype.kind not in "fiu":
        raise ValueError(f"{data.dtype} values; expected real numbers (float or int)")
    if data.ndim != 3 or data.shape[2] != 3 or data.shape[0] < 1:
        raise ValueError(f"shape {data.shape}; expected (frames, joints, 3), at least one frame")
    if data.shape[1] != len(names):
        listed = ", ".join(names[:30]) + (", ..." if len(names) > 30 else "")
        raise ValueError(f"{data.shape[1]} joints; {layout} has {len(names)} ({listed})")
    data = np.ascontiguousarray(data, np.float64)
    bad = int(np.count_nonzero(~(np.abs(data) <= LIMIT)))
    if bad:
        raise ValueError(f"{bad:,} values are NaN, infinite or beyond +-{LIMIT:g}")
    return data


def detect_up(positions):
    """``"y"`` or ``"z"``: the axis HumanML3D's joint ``positions`` (F, 22, 3) stand along, the
    one along which the head rises most above the ankles' midpoint (the median over frames)."""
    rise = np.median(positions[:, HUMANML3D.index("head")] - positions[:, [HUMANML3D.index("left_ankle"),
                                                                           HUMANML3D.index("right_ankle")]].mean(1), axis=0)
    return "y" if rise[1] >= rise[2] else "z"


def from_positions(positions, skeleton=None, frame_time=1 / HUMANML3D_FPS, up=None):
    """A ``Motion`` whose FK puts its joints at ``positions``.

    positions: (F, J, 3) finite world positions, in the clip's units: of HumanML3D's joints in
    its order (``HUMANML3D``) where ``skeleton`` is None (``humanml3d(up)`` carries them, up
    ``"y"`` or ``"z"``, None: ``detect_up``), else
    of the template ``skeleton``'s J joints (End Sites not counted) in its file order
    (``check_layout``). frame_time: seconds. The skeleton's OFFSETs give only directions (and
    where End Sites sit, scaled as their joint's bone): lengths are the data's, each bone's
    median.
    """
    from dataclasses import replace

    from scipy.spatial.transform import Rotation

    from mocap.kernels import from_positions as k
    from mocap.kernels.pose import quats_to_euler_continuous
    from mocap.motion import Motion
    from mocap.rotations import quat_conj, quat_rotate

    positions = check_positions(positions, joint_names(skeleton), "humanml3d" if skeleton is None else "the skeleton")
    if skeleton is None:
        skeleton = humanml3d(detect_up(positions) if up is None else up)
        positions = positions[:, [HUMANML3D.index(n) for n in joint_names(skeleton)]]
    check_layout(skeleton)
    sk = skeleton
    joints = np.flatnonzero(~sk.end_site)
    where = np.full(sk.n_joints, -1)
    where[joints] = np.arange(len(joints))
    parents = np.where(sk.parents[joints] >= 0, where[sk.parents[joints]], -1).astype(np.int64)
    rest = sk.offsets[joints]
    lengths = np.zeros(len(joints))
    apart = np.linalg.norm(positions[:, 1:] - positions[:, parents[1:]], axis=-1)  # (F, J - 1)
    lengths[1:] = np.median(apart, axis=0)
    placed = (sk.pos_cols[joints] >= 0).all(1)  # (J,) joints whose position channels place them
    placed[0] = False  # (the root's are its world position)
    free = placed & np.concatenate([[False], np.ptp(apart, axis=0) > FREE * lengths[1:]])
    aim, side_a, side_b = _aims(np.where(free, -2, parents), positions, lengths)
    framed = np.flatnonzero(side_a >= 0)
    norms = np.linalg.norm(rest, axis=1)
    offsets = rest * np.divide(lengths, norms, out=np.zeros_like(norms), where=norms > 0)[:, None]
    offsets[0] = rest[0]
    offsets[free] = rest[free]
    lost = [sk.names[joints[c]] for c in range(1, len(joints))
            if norms[c] == 0 and lengths[c] > TINY * lengths.max() and parents[c] not in framed and not placed[c]]
    if lost:
        raise ValueError(f"the skeleton has {', '.join(lost[:5])} at its parent's place (a zero OFFSET), so no direction "
                         "to place it by, but the positions have it apart")
    rest_frames = np.tile(np.eye(3), (len(joints), 1, 1))
    frames = np.empty((len(positions), len(framed), 3, 3))
    k.side_frames(frames, positions, framed, aim, side_a, side_b)
    for i, j in enumerate(framed):  # its children as the data has them about it, turned as the rest pose has them
        children = np.flatnonzero((parents == j) & ~free)
        local = np.median(np.einsum("fab,fca->fcb", frames[:, i], positions[:, children] - positions[:, j, None]), axis=0)
        used = (norms[children] > 0) & (np.linalg.norm(local, axis=1) > TINY * lengths.max())
        if used.any():
            with warnings.catch_warnings():  # (two children along one line leave a turn about it free: any serves)
                warnings.simplefilter("ignore", UserWarning)
                rest_frames[j] = Rotation.align_vectors(rest[children[used]], local[used])[0].as_matrix()
        offsets[children] = local @ rest_frames[j].T
    local_rot, world_rot = np.empty((2, len(positions), len(joints), 4))
    k.solve_rotations(local_rot, world_rot, positions, parents, aim, side_a, side_b, offsets, rest_frames)

    axes = np.where(sk.rot_axes[joints] >= 0, sk.rot_axes[joints], [0, 1, 2]).astype(np.int32)
    angles = np.empty((len(positions), len(joints), 3))
    restart = np.zeros(len(positions), bool)
    restart[:1] = True
    quats_to_euler_continuous(angles, local_rot, axes, np.zeros_like(angles), restart)
    channels = np.zeros((len(positions), sk.n_channels))
    for i, j in enumerate(joints):
        cols = sk.rot_cols[j]
        channels[:, cols[cols >= 0]] = np.rad2deg(angles[:, i, :int((cols >= 0).sum())])
        moved = sk.pos_cols[j] >= 0
        if placed[i]:  # (its place in its parent's frame, every frame)
            p = world_rot[:, parents[i]]
            channels[:, sk.pos_cols[j]] = quat_rotate(quat_conj(p), positions[:, i] - positions[:, parents[i]])
        else:
            channels[:, sk.pos_cols[j, moved]] = positions[:, i, moved] if i == 0 else offsets[i, moved]
    out = sk.offsets.copy()
    out[joints] = offsets
    for e in np.flatnonzero(sk.end_site):  # scaled as its joint's bone
        j = where[sk.parents[e]]
        out[e] = sk.offsets[e] * (lengths[j] / norms[j] if norms[j] > 0 else 1.0)
    return Motion(replace(sk, offsets=out), channels, float(frame_time))


def _aims(parents, positions, lengths):
    """``(aim, side_a, side_b)`` (J,): the child each joint aims at, and, for a joint with two
    children or more apart from it, its side line's ends: the two children pointing most apart
    (at the pelvis its hips), or where its children lie along one line (collars starting where
    the neck does), the two of their children pointing most apart (the shoulders); it aims at the
    child most across that line, or at one end; -1 where none. From the joints' ``parents`` (J,;
    -2 for one no parent aims at), ``positions`` (F, J, 3) and the bones' median ``lengths`` (J,)."""
    n = len(parents)
    aim, side_a, side_b = (np.full(n, -1, np.int64) for _ in range(3))
    apart = lengths > TINY * lengths.max()
    for j in range(n):
        children = np.flatnonzero(parents == j)
        kids = children[apart[children]]
        if not len(children):
            continue
        aim[j] = kids[0] if len(kids) else children[0]
        if len(kids) < 2:
            continue
        grandchildren = np.flatnonzero(np.isin(parents, kids) & apart)
        for ends in (kids, grandchildren):
            d = _unit(positions[:, ends] - positions[:, j, None])
            dots = np.median(np.einsum("fai,fbi->fab", d, d), axis=0)
            a, b = np.unravel_index(np.argmin(dots), dots.shape)
            line = _unit(d[:, a] - d[:, b])
            others = [c for c in kids if c not in (ends[a], ends[b])] or [kids[0]]
            across = [np.median(np.linalg.norm(np.cross(_unit(positions[:, c] - positions[:, j]), line), axis=-1)) for c in others]
            if max(across) > 1e-6:
                aim[j], side_a[j], side_b[j] = others[int(np.argmax(across))], ends[a], ends[b]
                break
    return aim, side_a, side_b


def _unit(v):
    """Vectors (..., 3) over their lengths (zero ones stay zero)."""
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.divide(v, n, out=np.zeros_like(v), where=n > 0)
