"""Joint positions in: ``from_positions``, a ``.npy`` of positions to a BVH clip with rotations
(``mocap.toolkit.from_positions``), and ``load_positions``, the checked read of that file."""

import os

from mocap.files import check_outputs, open_input
from mocap.ops.result import Result, UsageError, check_suffix

NPY_BYTES = 1 << 30  # the largest .npy read (a million HumanML3D frames in float64 are 0.53 GB)
MAX_FPS = 100_000.0


def from_positions(input, output, *, skeleton="humanml3d", fps=20.0, up=None):
    """The joint positions of the ``.npy`` ``input`` (F, J, 3) as the BVH ``output``.

    skeleton: ``"humanml3d"`` (HumanML3D's 22 joints, in its order) or a template BVH's path (its
    joints, End Sites not counted, in its file order). fps: frames a second (default 20,
    HumanML3D's). up: ``"y"`` or ``"z"``, the axis the ``humanml3d`` skeleton's rest pose stands
    along (default: detected, the axis the head rises along above the ankles; a template's rest
    pose is its own). The report:
    ``{"joints", "joint_error": {"mean", "max"}}``: how far the written clip's FK puts the joints
    from the input (the farthest joint's distance, its mean over frames and its maximum, in the
    input's units).
    """
    import numpy as np

    from mocap.bvh_stream import load
    from mocap.bvh_writer import save
    from mocap.toolkit.from_positions import check_layout, joint_names
    from mocap.toolkit.from_positions import from_positions as solve

    named = skeleton == "humanml3d"
    check_outputs({"-o": output}, {"IN": input, **({} if named else {"--skeleton": skeleton})})
    check_suffix(output, (".bvh",), "-o")
    if up is not None and not named:
        raise UsageError("--up is for --skeleton humanml3d: a template's rest pose stands as it was written")
    if up not in (None, "y", "z"):
        raise UsageError(f"--up must be y or z, found {up!r}")
    if not 0 < fps <= MAX_FPS:
        raise UsageError(f"--fps must be above 0 and at most {MAX_FPS:g}, found {fps:g}")
    layout = None if named else load(skeleton).skeleton
    if not named:
        try:
            check_layout(layout)
        except ValueError as e:
            raise ValueError(f"{skeleton}: {e}") from None
    names = joint_names(layout)
    positions = load_positions(input, names, "humanml3d" if named else skeleton)
    motion = solve(positions, layout, 1.0 / float(fps), up)
    save(motion, output)
    sk = motion.skeleton
    joints = np.flatnonzero(~sk.end_site)
    positions = positions[:, [names.index(sk.names[j]) for j in joints]]  # in the skeleton's order
    errors = np.linalg.norm(motion.fk(only="positions").positions[:, joints] - positions, axis=-1).max(axis=1)
    report = {"joints": len(names), "joint_error": {"mean": float(errors.mean()), "max": float(errors.max())}}
    return Result((str(output),), motion.n_frames, report, {"joint_error_max": report["joint_error"]["max"]})


def load_positions(path, names, layout):
    """The positions (F, J, 3) float64 in the ``.npy`` at ``path``, checked
    (``mocap.toolkit.from_positions.check_positions``: J = len(``names``), the joints of
    ``layout``, a name for messages); at most ``NPY_BYTES``, no pickled objects."""
    import numpy as np

    from mocap.toolkit.from_positions import check_positions

    with open_input(path) as f:
        size = os.fstat(f.fileno()).st_size
        if size > NPY_BYTES:
            raise ValueError(f"{path}: {size:,} bytes; joint positions are read up to {NPY_BYTES:,}")
        try:
            data = np.load(f, allow_pickle=False)
        except (ValueError, EOFError, OSError) as e:
            raise ValueError(f"{path}: not a .npy array of numbers ({e})") from None
    if not isinstance(data, np.ndarray):
        raise ValueError(f"{path}: an .npz archive; expected one .npy array of joint positions (frames, joints, 3)")
    try:
        return check_positions(data, names, layout)
    except ValueError as e:
        raise ValueError(f"{path}: {e}") from None
