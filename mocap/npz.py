"""World poses of a clip written to ``.npz`` straight to the file, a few thousand frames at a
time: the output of ``mocap fk`` never has to fit in memory.

The archive holds ``positions (N, J, 3)``, ``rotations (N, J, 4)`` ``(w, x, y, z)``, joint to
world, every joint and End Site (End Sites named ``"<parent>{end}"``), ``names (J,)``,
``parents (J,)``, ``end_site (J,)``, ``frames (N,)`` (the source's frame indices) and
``frame_time`` (seconds); ``numpy.load`` reads it.
"""

import zipfile

import numpy as np

from mocap.files import atomic_write

FK_FRAMES = 4096  # frames per FK call while writing


def write_poses(path, parts, frames):
    """Write the world poses of a clip to ``path``: ``parts()`` gives its ``N`` frames as
    consecutive ``Motion`` blocks (``mocap.bvh_stream.blocks``, read again for each array, so
    no more than a block is held; or ``[motion]``), ``frames`` (N,) their frame indices in the
    source. Returns ``(positions shape, rotations shape)``."""
    first = next(iter(parts()))
    sk, n = first.skeleton, len(frames)
    shapes = {"positions": (n, sk.n_joints, 3), "rotations": (n, sk.n_joints, 4)}
    small = {"names": np.array(sk.names), "parents": sk.parents, "end_site": sk.end_site,
             "frames": np.asarray(frames, np.int64), "frame_time": np.float64(first.frame_time)}

    def write(out):
        with zipfile.ZipFile(out, "w", zipfile.ZIP_STORED, allowZip64=True) as z:
            for which, shape in shapes.items():  # one FK pass for each: an entry is written whole
                with z.open(f"{which}.npy", "w", force_zip64=True) as f:
                    np.lib.format.write_array_header_2_0(f, {"descr": "<f8", "fortran_order": False, "shape": shape})
                    written = 0
                    for part in parts():
                        for a in range(0, part.n_frames, FK_FRAMES):
                            f.write(getattr(part.fk(slice(a, a + FK_FRAMES), only=which), which).tobytes())
                        written += part.n_frames
                    if written != n:
                        raise ValueError(f"{first.source}: {written} frames on this reading, {n} on the first: the file "
                                         f"changed while it was read")
            for name, value in small.items():
                with z.open(f"{name}.npy", "w") as f:
                    np.lib.format.write_array(f, np.asanyarray(value), allow_pickle=False)

    atomic_write(path, write)
    return tuple(shapes.values())
