"""Operations that read a clip and write what it holds: ``info``, ``fk``, ``convert``; and
``summary``, the description ``info`` gives."""

import json
import warnings

from mocap.files import atomic_write, check_outputs
from mocap.ops.result import Result, check_suffix


def info(file, output=None, *, allow_nan=False):
    """Describe the BVH ``file`` (``summary``, read a block at a time), and write it as JSON to
    ``output`` if given. allow_nan: keep NaN, infinite and out-of-range values as read."""
    from mocap.bvh_stream import blocks

    check_outputs({"-o": output}, {"FILE": file})
    s = summary(blocks(file, allow_nan=allow_nan))
    if output is not None:
        text = (json.dumps(s, indent=2) + "\n").encode()
        atomic_write(output, lambda f: f.write(text))
    return Result(() if output is None else (str(output),), s["n_frames"], s,
                  {k: s[k] for k in ("joints", "mapping", "up", "duration_s")})


def summary(parts):
    """A JSON-ready description of a clip from ``parts``, its consecutive ``Motion`` blocks
    (``mocap.bvh_stream.blocks``, or ``[motion]``): FK one block at a time, so a clip larger than
    memory is summarised in the memory of a block. The reader's warnings are listed and passed on."""
    import numpy as np

    from mocap.bvh_reader import BVHWarning
    from mocap.humanoid import ROLES
    from mocap.npz import FK_FRAMES
    from mocap.rotations import bounds
    from mocap.up_axis import head_rise, stature, up_of

    lo, hi, rises, n, first = np.full(3, np.inf), np.full(3, -np.inf), [], 0, None
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", BVHWarning)
        for part in parts:
            if first is None:
                first, body = part, _body(part.skeleton)
            for a in range(0, part.n_frames, FK_FRAMES):
                positions = part.fk(slice(a, a + FK_FRAMES)).positions
                box = bounds(positions)
                lo, hi = np.minimum(lo, box[0]), np.maximum(hi, box[1])
                if body is not None:
                    rises.append(head_rise(body, positions))
            n += part.n_frames
    notes = list(first.warnings) + [str(w.message) for w in caught if issubclass(w.category, BVHWarning)]
    for w in caught:
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    sk = first.skeleton
    orders = {}
    for j in np.flatnonzero(~sk.end_site):
        order = sk.rotation_order(j) or "none"
        orders[order] = orders.get(order, 0) + 1
    return {
        "file": first.source,
        "joints": int((~sk.end_site).sum()),
        "end_sites": int(sk.end_site.sum()),
        "roots": [sk.names[j] for j in np.flatnonzero(sk.parents < 0)],
        "channels_per_frame": sk.n_channels,
        "rotation_orders": orders,
        "n_frames": n,
        "frame_time": first.frame_time,
        "fps": 1.0 / first.frame_time,
        "duration_s": n * first.frame_time,
        "bounding_box": {"min": lo.tolist(), "max": hi.tolist()} if n else {"min": None, "max": None},
        "mapping": None if body is None else body.mapping.name,
        "body_parts": {} if body is None else {role: sk.names[body.joints[role]] for role in ROLES if role in body.joints},
        "up": str(up_of(np.concatenate(rises))) if n and rises else None,
        **(stature(np.concatenate(rises)) if n and rises else {"height": None, "units": None}),
        "joint_names": [sk.names[j] for j in np.flatnonzero(~sk.end_site)],
        "warnings": notes,
    }


def _body(skeleton):
    """The skeleton's humanoid mapping, or None."""
    from mocap.humanoid import humanoid

    try:
        return humanoid(skeleton)
    except ValueError:
        return None


def fk(file, output, *, frames=slice(None), allow_nan=False):
    """World positions and rotations of every joint and End Site of the BVH ``file`` to the .npz
    ``output`` (``mocap.npz.write_poses``), of the frames ``frames`` (a slice) selects: read a
    block at a time where it counts from the start. The report: ``{"positions", "rotations"}``,
    the arrays' shapes."""
    import numpy as np

    from mocap.bvh_stream import blocks, load
    from mocap.npz import write_poses

    check_outputs({"-o": output}, {"FILE": file})
    check_suffix(output, (".npz",), "-o")
    f = frames
    if (f.start or 0) >= 0 and (f.stop or 0) >= 0:  # read only the rows wanted, a block at a time (once to count them)
        parts = lambda: blocks(file, f, allow_nan=allow_nan)  # noqa: E731
        n = sum(p.n_frames for p in parts())
        rows = (f.start or 0) + (f.step or 1) * np.arange(n)
    else:  # counted from the end: the whole clip first
        motion = load(file, allow_nan=allow_nan)
        clip, rows = motion[f], np.arange(motion.n_frames)[f]
        parts = lambda: [clip]  # noqa: E731
    if not rows.size and f != slice(None):
        raise ValueError(f"--frames selects no frames of {file}")
    positions, rotations = write_poses(output, parts, rows)
    return Result((str(output),), int(rows.size), {"positions": positions, "rotations": rotations}, {})


def convert(input, output, *, allow_nan=False, force=False):
    """A normalised rewrite of the BVH ``input`` to ``output`` (a round trip). force: let
    ``output`` be ``input`` (None: say nothing of it where it is refused, as a batch has no
    such option)."""
    from mocap.bvh_stream import load
    from mocap.bvh_writer import save

    check_outputs({"OUTPUT": output}, {"INPUT": input}, force)
    check_suffix(output, (".bvh",), "OUTPUT")
    motion = load(input, allow_nan=allow_nan)
    save(motion, output, overwrite_input=bool(force), allow_nan=allow_nan)
    return Result((str(output),), motion.n_frames, None, {})
