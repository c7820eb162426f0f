"""``mirror``: a clip with left and right swapped and its motion reflected.

The plane of reflection is vertical, through the root's position in frame 0, its normal the
horizontal part of the hips' left-right line in frame 0 (world ``M = I - 2 n n^T``). Each joint
takes its counterpart's motion (``mirror_pairs``), so a left joint of the result lies where the
source's right joint lies, reflected. In the joints' own frames the reflection is ``S``, one a
joint (``reflection_normals``): along the coordinate axis the hips' line lies nearest at rest, or
another where the skeleton's frames are each bone's own (Bandai's), so that the mirrored
skeleton's OFFSETs are its own wherever it is symmetric (its counterparts' reflected by ``S``
where it is not, so that every joint still lies where it should). A joint's world rotation ``R``
becomes ``M R' S`` of its counterpart's ``R'``; below a root where ``S`` is a coordinate axis's
and its parent's, that is the counterpart's channels with the rotations about the other two
axes negated, exact to the bit, elsewhere a rotation written as continuous Euler angles; a
translation ``t`` becomes ``S_parent t'``. Mirroring twice gives back the clip.
"""

import numpy as np

SWAPS = (("Left", "Right"), ("left", "right"), ("LEFT", "RIGHT"))  # name parts that say a side
SIDE_LETTERS = {"L": "R", "R": "L", "l": "r", "r": "l"}  # a leading side letter (LThumb, lhand), a trailing one (Foot_L)
SUFFIX_SEPARATORS = "_.-"
SYMMETRIC = 1e-6  # of the largest OFFSET: children this near their counterparts' reflection are symmetric


def side_names(name):
    """The names a counterpart of the joint ``name`` may have: ``Left`` and ``Right`` swapped
    (any case), a leading ``L``/``R`` (``LThumb``, ``lhand``), or a trailing one after ``_``, ``.``
    or ``-`` (``Foot_L``, ``hand.r``)."""
    out = [name.replace(a, "\0").replace(b, a).replace("\0", b) for a, b in SWAPS if a in name or b in name]
    if name[:1] in SIDE_LETTERS:
        out.append(SIDE_LETTERS[name[0]] + name[1:])
    if len(name) > 2 and name[-2] in SUFFIX_SEPARATORS and name[-1] in SIDE_LETTERS:
        out.append(name[:-1] + SIDE_LETTERS[name[-1]])
    return out


def mirror_pairs(skeleton, body=None):
    """(J,) each joint's counterpart on the other side (itself on the centre line): the
    humanoid ``body``'s left and right roles, then names (``side_names``, each pair naming the
    other); an End Site's is the End Site of its parent's counterpart in the same place.
    ``ValueError`` where the pairs do not mirror the hierarchy or their channels differ."""
    from mocap.humanoid import LIMB_ROLES

    sk = skeleton
    pair = np.arange(sk.n_joints)
    index = sk._index
    for j, name in enumerate(sk.names):
        if sk.end_site[j]:
            continue
        other = next((index[n] for n in side_names(name) if n in index and name in side_names(n)), j)
        if not sk.end_site[other]:
            pair[j] = other
    if body is not None:
        for role in LIMB_ROLES:
            if f"left_{role}" in body.joints and f"right_{role}" in body.joints:
                left, right = body.joints[f"left_{role}"], body.joints[f"right_{role}"]
                pair[left], pair[right] = right, left
    for j in np.flatnonzero(sk.end_site):
        p = sk.parents[j]
        mine, theirs = (np.flatnonzero((sk.parents == q) & sk.end_site) for q in (p, pair[p]))
        if len(mine) != len(theirs):
            raise ValueError(f"cannot mirror: {sk.names[p]!r} has {len(mine)} End Sites, its counterpart "
                             f"{sk.names[pair[p]]!r} {len(theirs)}")
        pair[j] = theirs[np.searchsorted(mine, j)]
    for j, p in enumerate(pair):
        name, other = sk.names[j], sk.names[p]
        if pair[p] != j:
            raise ValueError(f"cannot mirror: {name!r} pairs with {other!r}, which pairs with {sk.names[pair[p]]!r}")
        up, their_up = sk.parents[j], sk.parents[p]
        if (up < 0) != (their_up < 0) or (up >= 0 and pair[up] != their_up):
            raise ValueError(f"cannot mirror: {name!r} and {other!r} are counterparts, their parents are not")
        if sk.channel_names(j) != sk.channel_names(p):
            raise ValueError(f"cannot mirror: {name!r} and {other!r} are counterparts with different channels "
                             f"({' '.join(sk.channel_names(j))} / {' '.join(sk.channel_names(p))})")
    return pair


def mirror(motion, mapping=None):
    """``motion`` mirrored (see the module): left and right joints swapped (``mirror_pairs``
    of its humanoid mapping, ``mapping``: a ``Mapping``, a file or a shipped name, default
    detected), reflected across the vertical plane through the root in frame 0 whose normal is
    the hips' horizontal left-right line in frame 0. The skeleton's OFFSETs are its counterparts'
    reflected by each joint's ``S`` (its own wherever it is symmetric). Roots need three rotation channels
    and three position channels or none; ``ValueError`` otherwise, or where no mapping fits."""
    from dataclasses import replace

    from mocap.gltf import rest_pose
    from mocap.humanoid import humanoid
    from mocap.ik import write_rotations
    from mocap.rotations import quat_mul
    from mocap.up_axis import up_of

    sk = motion.skeleton
    body = humanoid(sk, mapping)
    pair = mirror_pairs(sk, body)
    roots = np.flatnonzero(sk.parents < 0)
    for r in roots:
        if (sk.rot_cols[r] < 0).any() or (sk.pos_cols[r] < 0).any() != (sk.pos_cols[r] < 0).all():
            raise ValueError(f"cannot mirror: the root {sk.names[r]!r} needs three rotation channels, and three position "
                             f"channels or none (it has {' '.join(sk.channel_names(r)) or 'none'})")
    hips = [body.joint("left_hip"), body.joint("right_hip")]
    rest = rest_pose(motion).fk(only="positions").positions[0]
    normals = reflection_normals(sk, pair, int(np.argmax(np.abs(rest[hips[0]] - rest[hips[1]]))))
    above = normals[np.maximum(sk.parents, 0)]  # each joint's parent's S (a root's own)
    axis = np.where(np.isin(np.abs(normals), (0.0, 1.0)).all(1), np.argmax(np.abs(normals), axis=1), -1)  # S a coordinate axis's
    simple = (sk.parents >= 0) & (axis >= 0) & (normals == above).all(1)  # ... and the parent's: the channels' signs flip
    source = np.concatenate([np.arange(sk.channel_start[p], sk.channel_start[p] + sk.channel_count[p]) for p in pair])
    channels = motion.channels[:, source].copy()
    flip = sk.rot_cols[simple][(sk.rot_cols[simple] >= 0) & (sk.rot_axes[simple] != axis[simple, None])]
    channels[:, flip] *= -1.0  # S R' S: the rotations about the other two axes negated
    offsets = _reflected(sk.offsets[pair], above)
    offsets[roots] = sk.offsets[roots]
    moved = (sk.parents >= 0) & (sk.pos_cols >= 0).any(1)
    if motion.n_frames and moved.any():
        t = _reflected(motion.local_translations[:, pair[moved]], above[moved])
        j, a = np.nonzero(sk.pos_cols[moved] >= 0)
        channels[:, sk.pos_cols[moved][j, a]] = t[:, j, a]
    if not motion.n_frames:
        return replace(motion, skeleton=replace(sk, offsets=offsets), channels=channels)
    ends = [body.joint("head"), body.joint("left_ankle"), body.joint("right_ankle")]
    pose = motion.fk(joints=hips + ends)
    at = {int(j): k for k, j in enumerate(pose.joints)}
    p = pose.positions
    up = up_of(p[:, at[ends[0]]] - (p[:, at[ends[1]]] + p[:, at[ends[2]]]) / 2.0).vector
    across = p[0, at[hips[0]]] - p[0, at[hips[1]]]
    normal = across - across.dot(up) * up
    normal /= np.linalg.norm(normal)
    origin = motion.root_translations[0]
    for r in roots:  # M about the plane through the origin
        t = motion.local_translations[:, pair[r]]
        t = t - 2.0 * ((t - origin) @ normal)[:, None] * normal
        if (sk.pos_cols[r] >= 0).all():
            channels[:, sk.pos_cols[r]] = t
        else:
            offsets[r] = t[0]
    out = replace(motion, skeleton=replace(sk, offsets=offsets), channels=channels)
    turned = np.flatnonzero(~simple & (sk.rot_cols >= 0).all(1))  # the roots (M R' S) and the joints whose S is not their parent's (S_parent R' S)
    half = lambda u: np.concatenate([np.zeros(u.shape[:-1] + (1,)), u], axis=-1)  # noqa: E731  (a reflection's rotation part)
    before = np.where((sk.parents[turned] < 0)[:, None], normal, above[turned])
    local = quat_mul(quat_mul(half(before), motion.local_rotations[:, pair[turned]]), half(normals[turned]))
    return write_rotations(out, np.arange(motion.n_frames), turned, local)


def reflection_normals(skeleton, pair, axis):
    """(J, 3) the unit normal of the reflection ``S`` of each joint's frame: of a coordinate
    axis, its parent's, and (where its counterpart is itself) its parent's made square to its
    own children's OFFSETs, the one that takes its counterpart's children's OFFSETs (End Sites'
    too) onto its own children's (within ``SYMMETRIC``), its parent's where that does as well (a
    root's: along ``axis``, the hips' line at rest); where none does, the coordinate axis's that
    takes them nearest where the parent's is an axis's, else the reflection taking them nearest
    of all (``_nearest_reflection``). So the mirrored skeleton's OFFSETs are its own wherever it
    is symmetric, and the mirror's mirror chooses the same (CMU's shoulders, whose arms' OFFSETs
    differ by 0.1, came back 2 degrees turned when the nearest of a few was taken). A joint whose
    children have fewer than three rotation channels, or that has fewer itself, keeps its
    parent's, and none above one with one or two takes a normal off the axes (such angles only
    flip sign, about their fixed axes)."""
    sk = skeleton
    out = np.zeros((sk.n_joints, 3))
    some = (sk.rot_cols >= 0).any(1) & ~(sk.rot_cols >= 0).all(1)  # joints with one or two rotation channels ...
    for j in range(sk.n_joints - 1, 0, -1):  # ... or below them (children come after their parents)
        some[sk.parents[j]] |= some[j]
    scale = float(np.abs(sk.offsets).max()) or 1.0
    for j in range(sk.n_joints):  # (parents come first)
        first = np.eye(3)[axis] if sk.parents[j] < 0 else out[sk.parents[j]]
        out[j] = first
        children = np.flatnonzero(sk.parents == j)
        kids = children[~sk.end_site[children]]
        if sk.end_site[j] or not children.size or (sk.rot_cols[j] < 0).any() or (sk.rot_cols[kids] < 0).any():
            continue
        mine, theirs = sk.offsets[children], sk.offsets[pair[children]]
        candidates = [first, *np.eye(3)]
        if pair[j] == j and not some[j]:  # any S square to the offsets it must keep
            square = first - mine.T @ np.linalg.lstsq(mine.T, first, rcond=None)[0]
            if np.linalg.norm(square) > 1e-6:
                candidates.append(square / np.linalg.norm(square))
        misses = [float(np.abs(_reflected(theirs, u) - mine).sum()) for u in candidates]
        if min(misses) <= SYMMETRIC * scale:
            out[j] = candidates[0 if misses[0] <= min(misses) + 1e-12 * scale else int(np.argmin(misses))]
        elif np.isin(np.abs(first), (0.0, 1.0)).all():  # no S keeps them, the parent's an axis's: the nearest axis's,
            # the parent's among equals (an axis's reflection takes axes to axes: the mirror's mirror chooses the same)
            out[j] = candidates[int(np.argmin(misses[:4]))]
        else:  # ... the parent's not an axis's: the nearest of all (least squares), the same for the mirror's mirror
            out[j] = _nearest_reflection(mine, theirs, first)
    return out


def _nearest_reflection(mine, theirs, first):
    """(3,) the unit normal ``n`` whose reflection takes the vectors ``theirs`` (K, 3) nearest onto
    ``mine`` (K, 3) in least squares: ``|R b - a|^2 = |b - a|^2 + 4 (n . a)(n . b)``, so ``n`` is
    the eigenvector of the least eigenvalue of ``sum (a b^T + b a^T)``. Unlike a choice among a
    few, it is the mirror's own (mirrored, ``a`` and ``b`` become ``R b`` and ``R a``, whose
    product's least is ``R n``, the same reflection). A coordinate axis, or ``first``, within
    1e-9 of it is taken as that (exact channels); among equal least eigenvalues ``first`` is kept."""
    m = mine.T @ theirs
    values, vectors = np.linalg.eigh(m + m.T)
    least = vectors[:, values <= values[0] + 1e-12 * max(abs(values).max(), 1e-300)]
    if np.linalg.norm(least.T @ first) >= 1.0 - 1e-9:  # (``first`` lies in the least eigenspace)
        return first
    n = least[:, 0]
    for u in (first, *np.eye(3)):
        if abs(float(n @ u)) >= 1.0 - 1e-9:
            return u
    return n


def _reflected(v, normal):
    """(..., 3) the vectors ``v`` reflected across the planes of unit ``normal`` (..., 3),
    broadcast: ``v - 2 n (n . v)`` (along a coordinate axis: that component negated, exactly)."""
    return v - 2.0 * np.sum(v * normal, axis=-1, keepdims=True) * normal
