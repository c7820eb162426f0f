"""``Skeleton``: a joint hierarchy and its channel layout as a structure of arrays."""

from dataclasses import dataclass

import numpy as np

AXES = "XYZ"


@dataclass(frozen=True, eq=False)
class Skeleton:
    """A BVH hierarchy. Joints (End Sites included) are in file order, so ``parents[i] < i``.

    names: J joint names exactly as in the file; End Sites are named ``"<parent>{end}"`` (a name
    no BVH joint can have, since ``{`` ends a name), ``"<parent>{end2}"`` for a second one.
    parents: (J,) int32, -1 for a ROOT (``parents[0] == -1``; a file may hold several ROOTs).
    offsets: (J, 3) float64 OFFSETs, in the parent's frame and the file's units.
    end_site: (J,) bool, True for End Sites.
    channel_start, channel_count: (J,) int32, where each joint's channels sit in a frame row.
    pos_cols: (J, 3) int32 column of the X, Y, Z position channel, -1 where absent.
    rot_cols, rot_axes: (J, 3) int32 columns and axis codes (0 = X, 1 = Y, 2 = Z) of the rotation
    channels in the order listed, -1 padded; they compose intrinsically in that order.

    Position channels replace the matching component of the OFFSET, for a ROOT as for any other
    joint (as Blender and bvhio read them): a root's position channels are its position.
    """

    names: tuple
    parents: np.ndarray
    offsets: np.ndarray
    end_site: np.ndarray
    channel_start: np.ndarray
    channel_count: np.ndarray
    pos_cols: np.ndarray
    rot_cols: np.ndarray
    rot_axes: np.ndarray

    def __getstate__(self):
        """What a pickle holds: the fields, not the humanoid body ``mocap.humanoid`` keeps with them
        nor partial FK's columns (``mocap.motion``; worked out again where they are asked for)."""
        return {k: v for k, v in self.__dict__.items() if k not in ("_humanoid", "_columns_of")}

    def __post_init__(self):
        parents = self.parents
        if parents.ndim != 1 or len(parents) != len(self.names) or len(parents) == 0:
            raise ValueError("a skeleton needs one parent index per joint, and at least one joint")
        if parents[0] != -1 or np.any(parents >= np.arange(len(parents))):
            raise ValueError("parents must satisfy parents[0] == -1 and parents[i] < i")
        if len(set(self.names)) != len(self.names):
            raise ValueError("joint names must be unique")
        for a in (self.parents, self.offsets, self.end_site, self.channel_start, self.channel_count,
                  self.pos_cols, self.rot_cols, self.rot_axes):
            a.setflags(write=False)

    @property
    def n_joints(self):
        """Number of joints, End Sites included."""
        return len(self.names)

    @property
    def n_channels(self):
        """Values per frame row."""
        return int(self.channel_count.sum())

    def index(self, name):
        """Index of the joint called ``name`` (an index is checked and passed through);
        ``KeyError`` with close matches for an unknown name, ``IndexError`` out of range."""
        if isinstance(name, (int, np.integer)):
            if not 0 <= name < self.n_joints:
                raise IndexError(f"joint indices must lie in [0, {self.n_joints}), found {name}")
            return int(name)
        try:
            return self._index[name]
        except KeyError:
            import difflib

            near = difflib.get_close_matches(str(name), self.names, n=3)
            hint = f"; did you mean {', '.join(map(repr, near))}?" if near else ""
            raise KeyError(f"no joint named {name!r}{hint}") from None

    @property
    def layout(self):
        """The arrays as the kernels take them, one ``mocap.kernels.fk.Layout`` (built once)."""
        layout = self.__dict__.get("_layout")
        if layout is None:
            from mocap.kernels.fk import Layout

            layout = Layout(self.parents.astype(np.int32, copy=False), self.offsets.astype(np.float64, copy=False),
                            *(a.astype(np.int32, copy=False) for a in (self.pos_cols, self.rot_cols, self.rot_axes)))
            object.__setattr__(self, "_layout", layout)
        return layout

    @property
    def _index(self):
        cache = self.__dict__.get("_index_cache")
        if cache is None:
            cache = {n: i for i, n in enumerate(self.names)}
            object.__setattr__(self, "_index_cache", cache)
        return cache

    @property
    def subtrees(self):
        """(J, J) bool, read-only: ``subtrees[a, j]`` is whether joint ``j`` is ``a`` or below it
        (computed once)."""
        below = self.__dict__.get("_subtrees")
        if below is None:
            below = np.zeros((self.n_joints, self.n_joints), bool)
            for j, p in enumerate(self.parents):  # parents come first
                if p >= 0:
                    below[:, j] = below[:, p]
                below[j, j] = True
            below.flags.writeable = False
            object.__setattr__(self, "_subtrees", below)
        return below

    def children(self, i):
        """Indices of the direct children of joint ``i``, in file order."""
        return np.flatnonzero(self.parents == i)

    def rotation_order(self, i):
        """Rotation channel axes of joint ``i`` in the order listed, e.g. ``"ZYX"`` ("" if none)."""
        return "".join(AXES[a] for a in self.rot_axes[i] if a >= 0)

    def channel_names(self, i):
        """Channel names of joint ``i`` in file order, e.g. ``["Xposition", ..., "Zrotation"]``."""
        names = {}
        for axis, col in enumerate(self.pos_cols[i]):
            if col >= 0:
                names[col] = AXES[axis] + "position"
        for axis, col in zip(self.rot_axes[i], self.rot_cols[i]):
            if col >= 0:
                names[col] = AXES[axis] + "rotation"
        return [names[c] for c in sorted(names)]

    def with_ancestors(self, joints):
        """Sorted indices of ``joints`` and all their ancestors: what FK needs to place them."""
        keep = np.zeros(self.n_joints, bool)
        for j in np.atleast_1d(joints):
            while j >= 0 and not keep[j]:
                keep[j] = True
                j = self.parents[j]
        return np.flatnonzero(keep)
