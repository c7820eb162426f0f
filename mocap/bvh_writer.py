"""Write a ``Motion`` as BVH text.

The hierarchy, names, channel lists and orders, End Sites and their offsets, and the
``Frame Time`` spelling are kept; layout is normalised (a tab a level, up to ``MAX_INDENT``; LF
line breaks). Numbers are written as the shortest text that reads back to the same float64
(``repr``, with a trailing ``.0`` dropped), so read -> write -> read gives bit-identical arrays; the
frame rows by ``kernels.bvh_format``, in parallel blocks.
"""

import numpy as np

from mocap.bvh_reader import LIMIT
from mocap.files import atomic_write, check_not_input

BLOCK_VALUES = 8192  # values a row block holds about (a parallel task)
BLOCKS = 32  # row blocks formatted and written at a time
MAX_INDENT = 32  # tabs at most: deeper levels are not indented further (the text stays linear in the depth)


def _number(x):
    text = repr(float(x))
    return text[:-2] if text.endswith(".0") else text


def _row_blocks(channels):
    """The frame rows' text, one line per frame, in blocks of bytes, in order (memoryviews into a
    buffer the next block overwrites)."""
    from mocap.kernels.bvh_format import VALUE_BYTES, format_rows

    n_rows, n_cols = channels.shape
    per_block = max(1, BLOCK_VALUES // max(n_cols, 1))
    channels = np.ascontiguousarray(channels)
    out = np.empty((min(BLOCKS, -(-n_rows // per_block)), per_block * (n_cols * VALUE_BYTES + 1)), np.uint8)
    ends = np.empty(len(out), np.int64)
    for a in range(0, n_rows, BLOCKS * per_block):
        rows = channels[a:a + BLOCKS * per_block]
        used = -(-len(rows) // per_block)
        format_rows(out[:used], ends[:used], rows, per_block)
        for b in range(used):
            yield memoryview(out[b, :ends[b]])


def hierarchy_text(skeleton):
    """The HIERARCHY section of ``skeleton``, ending with a line break."""
    lines = ["HIERARCHY"]
    open_joints = []
    for j in range(skeleton.n_joints):
        parent = skeleton.parents[j]
        while open_joints and open_joints[-1] != parent:
            open_joints.pop()
            lines.append("\t" * min(len(open_joints), MAX_INDENT) + "}")
        pad = "\t" * min(len(open_joints), MAX_INDENT)
        if skeleton.end_site[j]:
            lines.append(pad + "End Site")
        else:
            lines.append(pad + ("ROOT " if parent < 0 else "JOINT ") + skeleton.names[j])
        lines.append(pad + "{")
        lines.append(pad + "\tOFFSET " + " ".join(_number(v) for v in skeleton.offsets[j]))
        if not skeleton.end_site[j]:
            chans = skeleton.channel_names(j)
            lines.append(pad + f"\tCHANNELS {len(chans)}" + "".join(" " + c for c in chans))
        open_joints.append(j)
    while open_joints:
        open_joints.pop()
        lines.append("\t" * min(len(open_joints), MAX_INDENT) + "}")
    return "\n".join(lines) + "\n"


def _header_text(motion):
    """The HIERARCHY and MOTION header lines of ``motion``'s file."""
    text = motion.frame_time_text
    if text is None or float(text) != motion.frame_time:
        text = repr(motion.frame_time)
    return hierarchy_text(motion.skeleton) + f"MOTION\nFrames: {motion.n_frames}\nFrame Time: {text}\n"


def to_text(motion):
    """The whole BVH file of ``motion`` as a string."""
    return _header_text(motion) + b"".join(map(bytes, _row_blocks(motion.channels))).decode("ascii")


def save(motion, path, overwrite_input=False, allow_nan=False):
    """Write ``motion`` to ``path`` atomically. Refuses to replace the file it was loaded from
    (``motion.source``) unless ``overwrite_input=True``, and, unless ``allow_nan=True``, to
    write values the reader would refuse (NaN, infinite, beyond ``+-LIMIT``)."""
    check_not_input(path, [motion.source], overwrite_input)
    if not allow_nan:
        from mocap.kernels.bvh_format import count_outside

        for what, values in (("channel", motion.channels), ("OFFSET", motion.skeleton.offsets)):
            bad = count_outside(values, LIMIT)
            if bad:
                raise ValueError(f"cannot write {path}: {bad:,} {what} values are NaN, infinite or beyond "
                                 f"+-{LIMIT:g} (allow_nan=True writes them; on the command line, mocap convert --allow-nan)")
    def write(f):  # a block of rows at a time: the text of the whole clip is never held
        f.write(_header_text(motion).encode("utf-8"))
        for block in _row_blocks(motion.channels):
            f.write(block)

    atomic_write(path, write)
