"""Read BVH files a block of lines at a time: ``load`` a clip without ever holding the file's
bytes, or take it as consecutive ``blocks`` of frames without holding the clip (summaries, FK
written to npz and frame ranges of files larger than memory: ``mocap info``, ``mocap fk``).

The parser of ``mocap.bvh_reader`` (same checks, messages and warnings; lines counted across
blocks) is fed about ``BLOCK_BYTES`` of whole lines at a time.
"""

import os
import re
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np

from mocap.bvh_reader import BVHWarning, _Cut, _header, _parse_rows, _row_notes, _Source
from mocap.files import open_input
from mocap.motion import Motion

BLOCK_BYTES = 1 << 24
MAX_LINE_BYTES = 1 << 26  # a line with no break in this many bytes is parsed unfinished (to say what is wrong)
HEADER_BYTES = 1 << 28  # the most read to find a header's end (a million joints take about 100 MB)
_FRAME_TIME_LINE = re.compile(rb"frame[ \t\f\v]+time[^\r\n]*[\r\n]", re.IGNORECASE)


def _breaks(data):
    """Line breaks (LF, CRLF, lone CR) in ``data``."""
    n = data.count(b"\n")
    return n + data.count(b"\r") - data.count(b"\r\n") if b"\r" in data else n


def _head(f, path, allow_nan):
    """``(header, its _Source, whole)``: the file read from the start in growing prefixes until its
    header parses with bytes to spare, or fails before the prefix's end, or ``HEADER_BYTES`` or
    the whole file are read (then what was read is taken as the file; ``whole``: it is all of it,
    for ``_rows`` to parse without reading again). A later prefix without a ``Frame Time:`` line is
    not parsed (it cannot hold the whole header); the first always is, so a file that is no BVH
    fails at once, however large. No read asks for more than the file holds (a read allocates
    what it asks for)."""
    first = size = 1 << 20
    while True:
        f.seek(0)
        want = min(size, os.fstat(f.fileno()).st_size + 1)
        data = f.read(want)
        whole = len(data) < want
        last = whole or size >= HEADER_BYTES
        if last or size == first or _FRAME_TIME_LINE.search(data):
            try:
                head = _header(_Source(data, path, cut=not last), allow_nan)
                if last or head.rows_at < len(data):
                    return head, _Source(data, path), whole
            except _Cut:
                pass
        size *= 4


def load(path, strict=False, allow_nan=False):
    """Read the BVH file at ``path`` into a ``Motion`` (conventions: ``mocap.bvh_reader``).

    strict: make frame-count disagreements and an incomplete last row errors, not warnings.
    allow_nan: keep NaN, infinite and out-of-range (beyond ``+-LIMIT``) values instead of raising.
    The file is read a block at a time into a frame array sized from the first block's rows per
    byte (grown if the file's later rows are shorter): memory is the clip's channels and a block,
    never the whole file's bytes.
    """
    path = Path(path)
    notes = []
    with open_input(path) as f:
        head, head_src, whole = _head(f, str(path), allow_nan)
        n_cols = head.skeleton.n_channels
        rows_bytes = os.fstat(f.fileno()).st_size - head.rows_at
        values, n = np.empty((0, n_cols)), 0

        def room(slots, end):  # the clip's rows from n on, at least ``slots`` of them, for the block that ends at byte
            nonlocal values  # ``end`` of the file: each block is parsed straight into them (grown, all kept)
            if n + slots > len(values):
                estimate = int((n + slots) * rows_bytes / max(end - head.rows_at, 1) * 1.02) + 64
                bound = (rows_bytes + 1) // (2 * n_cols) + 1 if n_cols else estimate  # two bytes a value at least
                grown = np.empty((max(min(estimate, bound), n + slots), n_cols))
                grown[:len(values)] = values
                values = grown
            return values[n:]

        for part in _rows(f, str(path), head, head_src, whole, slice(None), strict, allow_nan, BLOCK_BYTES, notes, room):
            n += len(part)
    for note in notes:
        warnings.warn(note, BVHWarning, stacklevel=2)
    return Motion(head.skeleton, values[:n], head.frame_time, head.frame_time_text, source=str(path), warnings=tuple(notes))


def blocks(path, frames=slice(None), strict=False, allow_nan=False, block_bytes=BLOCK_BYTES):
    """The clip at ``path`` as consecutive ``Motion`` blocks of its frames ``frames`` (a slice
    with non-negative start and stop, positive step). Warnings as ``load``'s, when the file was
    read to its end: a ``frames`` stop ends the reading with the block that holds it, and what
    follows is not read."""
    if (frames.start or 0) < 0 or (frames.stop or 0) < 0 or (frames.step or 1) < 1:
        raise ValueError(f"frames must have a non-negative start and stop and a positive step, found {frames}")
    notes = []
    with open_input(path) as f:
        head, head_src, whole = _head(f, str(path), allow_nan)
        clip = Motion(head.skeleton, np.empty((0, head.skeleton.n_channels)), head.frame_time, head.frame_time_text,
                      source=str(path))
        empty = True
        for part in _rows(f, str(path), head, head_src, whole, frames, strict, allow_nan, block_bytes, notes):
            empty = False
            yield replace(clip, channels=part)
        if empty:  # a clip without frames (or none in the range) is one empty block
            yield clip
    for note in notes:
        warnings.warn(note, BVHWarning, stacklevel=2)


def header(path):
    """The header of the BVH file at ``path`` (``skeleton``, ``frame_time``, ``n_header``: its
    ``Frames:`` count, ...), reading only as far as it."""
    with open_input(path) as f:
        return _head(f, str(path), allow_nan=False)[0]


def _rows(f, path, head, head_src, whole, frames, strict, allow_nan, block_bytes, notes, room=None):
    """The channel rows (n, C) of ``frames`` from the open file ``f`` whose header ``head`` is
    parsed, a block at a time; the reader's warning texts appended to ``notes`` at the end. The
    first block is parsed from what ``_head`` read (``head_src``; ``whole``: the whole file), the
    rest read. ``room(R, end)``: ``_parse_rows``' (each block's rows parsed into what it gives; the
    block ends at byte ``end`` of the file); with it, each block after the first has its rows
    estimated from those before, not counted."""
    start, stop, step = frames.start or 0, frames.stop, frames.step or 1
    data = head_src.data
    at = max(data.rfind(b"\n", 0, head.rows_at), data.rfind(b"\r", 0, head.rows_at)) + 1
    line, row, partial = 1 + _breaks(data[:at]), 0, None  # each block starts at a line start, counted from the
    src, lo = head_src, head.rows_at  # file's first (``line``); the first block is ``data`` from its start
    top = min(len(data), at + block_bytes)
    last = whole and top == len(data)
    cut = top if last else _cut(data, lo, top)
    buffer = None
    while stop is None or row < stop:  # a frame range ends the reading: the rest is not checked
        if cut is None:  # the next block read from ``at``
            if buffer is None:  # read into again and again: no fresh pages
                buffer = bytearray(max(1, min(block_bytes, os.fstat(f.fileno()).st_size - at + 1)))
            f.seek(at)  # a block ends at a line start: the rest of what was read is read again
            n = f.readinto(buffer)
            last = n < len(buffer)
            if last:
                del buffer[n:]  # the file's end: the block is exactly the rest of the file
            cut = n if last else _cut(buffer, 0, n)
            if cut is None and n < block_bytes + MAX_LINE_BYTES:
                buffer = bytearray(n + block_bytes)  # no line break yet: read on
                continue
            cut = cut or n  # a line longer than any row: parsed as it is, to say what is wrong with it
            src, lo, begin = _Source(buffer, path, line), max(head.rows_at - at, 0), at
        else:
            begin = 0  # the first block: ``data`` holds the file from its start
        block = None if room is None else lambda slots, end=begin + cut: room(slots, end)
        rate = row / (at - head.rows_at) if room and row else None  # rows a byte so far: the block's last chunk estimated
        values, partial, breaks = _parse_rows(src, lo, head.skeleton.n_channels, allow_nan, last, cut, block, rate)
        partial = None if partial is None else src.where(partial)
        first, end = max(start - row, 0), len(values) if stop is None else min(stop - row, len(values))
        first += (start - row - first) % step
        if first < end:
            yield values[first:end:step]
        row, line, at, cut = row + len(values), line + breaks, begin + cut, None
        if last:
            notes += _row_notes(partial, row, head, head_src, strict)
            return


def _cut(data, lo, hi):
    """Where ``data[lo:hi]`` may end a block: after its last LF, or its last CR not at its end
    (which may start a CRLF); None if neither."""
    lf = data.rfind(b"\n", lo, hi)
    if lf >= 0:
        return lf + 1
    cr = data.rfind(b"\r", lo, hi - 1)
    return cr + 1 if cr >= 0 else None
