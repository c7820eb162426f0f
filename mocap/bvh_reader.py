"""Read BVH files into a ``Motion``.

Reading conventions (the same as ``mocap.Skeleton``):

- position channels replace the matching OFFSET component, on ROOTs and on other joints alike,
  so a root's position channels are its world position (its OFFSET is not added, as in Blender);
- rotation channels compose intrinsically in the order listed, in degrees;
- End Sites become joints named ``"<parent>{end}"``, which can never collide with a real joint
  (PyMO files have real joints called ``LeftHand_End``).

Tolerated as real files have them: LF, CRLF, CR-only and mixed line breaks, a UTF-8 byte-order
mark, tabs and runs of blanks anywhere, names (up to 128 bytes) with any characters but blanks at
their ends and braces, ``CHANNELS 0`` joints, leaf joints without End Site, per-joint rotation orders,
``Frame time:`` / ``Frame Time:0.01`` spellings, and a ``Frames:`` count that disagrees with the
rows present (a warning; an error with ``strict=True``). Everything else raises
``BVHParseError`` with ``path:line:col:``, what was expected and what was found (at most 40
characters of it).

Numbers: values beyond ``+-LIMIT`` (1e12) are refused like NaN and infinity, since FK and IK
square and sum them; ``allow_nan=True`` keeps all three as read. Frame times lie in
``FRAME_TIME`` (a microsecond to hours). Reading takes time linear in the file's size (no
backtracking pattern; each name scanned once) and memory of at most about five times it: the frame
array is sized by the rows the bytes can hold, never by a header count or line breaks.
"""

import re
import warnings
from typing import NamedTuple

import numba
import numpy as np

from mocap.kernels import bvh_text
from mocap.motion import Motion
from mocap.skeleton import AXES, Skeleton

_CODES = {f"{a}{kind}".lower(): 3 * k + i for k, kind in enumerate(("position", "rotation")) for i, a in enumerate(AXES)}
_TOKEN = re.compile(rb"[{}]|[^\s{}]+")
# Unambiguous (every digit run can end only one way), so a failed match costs linear time.
_NUMBER = re.compile(rb"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?|[+-]?(?:inf|infinity|nan)", re.IGNORECASE)
_FRAMES = re.compile(rb"frames[ \t\f\v]*:[ \t\f\v]*", re.IGNORECASE)  # blanks: bytes.split()'s, as in the rows
_FRAME_TIME = re.compile(rb"frame[ \t\f\v]+time[ \t\f\v]*:[ \t\f\v]*", re.IGNORECASE)
_NAME = re.compile(rb"[^\r\n{]*")  # a joint name runs to its line's end or its brace
_CHUNK_BYTES = 1 << 18
_TRAILING_SPACE = re.compile(rb"\s*\Z")
_REST_OF_LINE = re.compile(rb"[ \t\f\v]*(?:\r\n|\r|\n)?")
_SPACES = re.compile(rb"\s*")
_WORD = re.compile(rb"\S*")
_COUNT = re.compile(rb"\+?\d{1,18}")  # a count int64 holds
MAX_NAME = 128  # bytes of a joint name
MAX_TOKEN = 1 << 20  # bytes of a header token judged by what is read of it
LIMIT = 1e12  # largest magnitude read as a number: every sum, square and product of FK and IK stays finite
KEEP = "(keep it: allow_nan=True; on the command line, mocap info, fk or convert --allow-nan)"
FRAME_TIME = (1e-6, 1e4)  # seconds: the frame times read


class BVHParseError(ValueError):
    """A malformed BVH file; the message starts with ``path:line:col:``."""


class BVHWarning(UserWarning):
    """A defect the reader recovered from (e.g. a frame count that disagrees with the rows)."""


def _describe(token):
    if not token:
        return "the end of the file"
    text = token.decode("utf-8", "replace")
    return repr(text if len(text) <= 40 else text[:40] + "...")


class _Cut(Exception):
    """The parse of a prefix of the file (``_Source(cut=True)``) reached its end: read more."""


class _Source:
    """The file's bytes (or a block of its lines from line ``first_line``), with byte offset ->
    ``path:line:col`` for messages. ``cut``: the bytes are a prefix of the file, and a token or
    blanks reaching their end raise ``_Cut`` (more of the file may say otherwise)."""

    def __init__(self, data, path, first_line=1, cut=False):
        self.data = data
        self.path = path
        self.first_line = first_line
        self.cut = cut

    def reached(self, start, end):
        """``_Cut`` where what runs from ``start`` to ``end`` may go on past the end of a cut
        source: blanks, or a token shorter than ``MAX_TOKEN`` (a longer one is judged as read)."""
        if self.cut and end >= len(self.data) and end - start < MAX_TOKEN:
            raise _Cut

    def where(self, pos):
        d = self.data
        line = self.first_line + d.count(b"\n", 0, pos) + d.count(b"\r", 0, pos) - d.count(b"\r\n", 0, pos)
        start = max(d.rfind(b"\n", 0, pos), d.rfind(b"\r", 0, pos)) + 1
        col = 1 + len(d[start:pos].decode("utf-8", "replace"))
        return f"{self.path}:{line}:{col}"

    def error(self, pos, message):
        return BVHParseError(f"{self.where(pos)}: {message}")


class _Tokens:
    """Hierarchy tokens: braces, and runs of anything else between blanks."""

    def __init__(self, src, pos):
        self.src = src
        self.pos = pos  # where the next search starts
        self.at = pos  # where the last token started

    def next(self):
        self.at, self.pos = self._find()
        return self.src.data[self.at:self.pos]

    def _peek(self):
        start, end = self._find()
        return self.src.data[start:end]

    def _find(self):
        """(start, end) of the next token, (len, len) at the end."""
        data = self.src.data
        m = _TOKEN.search(data, self.pos)
        start, end = (m.start(), m.end()) if m else (len(data), len(data))
        self.src.reached(start, end)
        return start, end

    def expect(self, what, ok):
        tok = self.next()
        if not ok(tok):
            raise self.src.error(self.at, f"expected {what}, found {_describe(tok)}")
        return tok

    def name(self, keyword):
        """The rest of the line after ``keyword`` up to a ``{``: a joint name (bytes, from
        ``at``), spaces allowed."""
        raw = _NAME.match(self.src.data, self.pos).group()
        name = raw.strip()
        at = self.pos + (len(raw) - len(raw.lstrip()))
        self.src.reached(at, self.pos + len(raw))
        if not name or b"}" in name:
            found = name or self._peek()
            raise self.src.error(self.pos, f"expected a joint name after {keyword}, found {_describe(found)}")
        self.at = at
        if len(name) > MAX_NAME:
            raise self.src.error(self.at, f"a joint name of {len(name):,} bytes (at most {MAX_NAME}): {_describe(name)}")
        self.pos += len(raw)
        return name

    def number(self, what, allow_nan):
        tok = self.next()
        if not _NUMBER.fullmatch(tok):
            raise self.src.error(self.at, f"expected {what} (a number), found {_describe(tok)}")
        value = float(tok)
        if not allow_nan and not abs(value) <= LIMIT:
            raise self.src.error(self.at, f"{what} is {_describe(tok)}, not a finite number within +-{LIMIT:g} {KEEP}")
        return value


def _decoded(name):
    """A joint name's bytes as text: UTF-8, else Latin-1."""
    try:
        return name.decode("utf-8")
    except UnicodeDecodeError:
        return name.decode("latin-1")


def _keyword(tok, word):
    return tok.lower() == word


_SCAN = 4096  # nodes a bvh_text.scan_nodes call reads at most


class _Tree:
    """The hierarchy read so far: joint ``names`` and ``parents`` in file order, chunks of the
    other fields (``offsets``, ``end_site``, channel ``counts`` and ``codes``: ``_CODES``), the
    joints still open (``stack``), and ``scan``: nodes read but not yet added, in the arrays of
    ``bvh_text.scan_nodes`` (kinds, name spans, offsets, channels, closing braces)."""

    def __init__(self, src):
        self.src = src
        self.names, self.parents, self.stack = [], [], []
        self.offsets, self.end_site, self.counts, self.codes = [], [], [], []
        self.name_at, self.n_end = {}, {}
        self.scan = (np.empty(_SCAN, np.int8), np.empty((_SCAN, 2), np.int64), np.empty((_SCAN, 3)),
                     np.empty((_SCAN, 7), np.int8), np.empty(_SCAN, np.int64))

    def end_name(self):
        """The name the next End Site in the innermost open joint gets."""
        k = self.n_end.get(self.stack[-1], 0) + 1
        return f"{self.names[self.stack[-1]]}{{end{'' if k == 1 else k}}}"

    def check_name(self, name, at):
        """``BVHParseError`` if a joint is named ``name`` (found at byte ``at``) already."""
        if name in self.name_at:
            raise self.src.error(at, f"duplicate joint name {name!r} (first at {self.src.where(self.name_at[name])})")

    def add(self, n):
        """Add the first ``n`` nodes of ``scan``, then close the joints their braces close."""
        kinds, spans, offsets, channels, closes = (column[:n] for column in self.scan)
        data, names, parents, stack = self.src.data, self.names, self.parents, self.stack
        self.offsets.append(offsets.copy())
        self.end_site.append(kinds == bvh_text.END)
        self.counts.append(channels[:, 0].astype(np.int32))
        self.codes.append(channels[:, 1:][np.arange(6) < channels[:, :1]])
        for kind, (a, b), c in zip(kinds.tolist(), spans.tolist(), closes.tolist()):
            if kind == bvh_text.END:
                name = self.end_name()
                self.n_end[stack[-1]] = self.n_end.get(stack[-1], 0) + 1
            else:
                name = _decoded(data[a:b])
                self.check_name(name, a)
                self.name_at[name] = a
            parents.append(stack[-1] if stack else -1)
            stack.append(len(names))
            names.append(name)
            if c:
                del stack[-c:]

    def skeleton(self):
        start, count, pos_cols, rot_cols, rot_axes = _layout(np.concatenate(self.counts), np.concatenate(self.codes))
        return Skeleton(names=tuple(self.names), parents=np.array(self.parents, np.int32), offsets=np.concatenate(self.offsets),
                        end_site=np.concatenate(self.end_site), channel_start=start, channel_count=count,
                        pos_cols=pos_cols, rot_cols=rot_cols, rot_axes=rot_axes)


def _quick_nodes(tokens, tree):
    """Read the nodes of the usual form (``bvh_text.scan_nodes``) from ``tokens.pos`` into
    ``tree`` while they follow; tokens end after the last one's braces. Returns how many."""
    buf, total = np.frombuffer(tokens.src.data, np.uint8), 0
    while True:
        n, tokens.pos = bvh_text.scan_nodes(buf, tokens.pos, len(buf), len(tree.stack), LIMIT, *tree.scan)
        tree.add(n)
        total += n
        if n < _SCAN:
            return total


def _slow_node(tokens, tree, tok, allow_nan):
    """Read the node that ``tok`` (just read) opens into ``tree`` token by token, with every
    check; returns the token after it and its closing braces."""
    src = tokens.src
    kinds, spans, offsets, channels, closes = tree.scan
    is_end = _keyword(tok, b"end")
    if is_end:
        tokens.expect("'Site' after 'End'", lambda t: _keyword(t, b"site"))
        name = tree.end_name()
        kinds[0], spans[0] = bvh_text.END, -1
    else:
        raw = tokens.name(tok.decode().upper())
        name = _decoded(raw)
        tree.check_name(name, tokens.at)
        kinds[0], spans[0] = bvh_text.JOINT, (tokens.at, tokens.at + len(raw))
    tokens.expect(f"'{{' after {name!r}", lambda t: t == b"{")
    offset, chans, seen_channels = None, [], False
    while True:  # OFFSET and CHANNELS, in either order
        tok = tokens.next()
        if _keyword(tok, b"offset"):
            if offset is not None:
                raise src.error(tokens.at, f"second OFFSET in {name!r}")
            offset = [tokens.number(f"OFFSET {a} of {name!r}", allow_nan) for a in AXES]
        elif _keyword(tok, b"channels"):
            if is_end:
                raise src.error(tokens.at, f"an End Site cannot have CHANNELS ({name!r})")
            if seen_channels:
                raise src.error(tokens.at, f"second CHANNELS in {name!r}")
            seen_channels = True
            count = tokens.expect("a channel count from 0 to 6", lambda t: len(t) == 1 and t in b"0123456")
            for _ in range(int(count)):
                ch = tokens.expect("a channel name (Xposition ... Zrotation)", lambda t: t.lower().decode("latin-1") in _CODES)
                code = _CODES[ch.lower().decode()]
                if code in chans:
                    raise src.error(tokens.at, f"duplicate channel {ch.decode()} in {name!r}")
                chans.append(code)
        else:
            break
    if offset is None:
        raise src.error(tokens.at, f"expected OFFSET in {name!r}, found {_describe(tok)}")
    if is_end and tok != b"}":
        raise src.error(tokens.at, f"expected '}}' to close {name!r}, found {_describe(tok)}")
    offsets[0], channels[0, :1 + len(chans)], closes[0] = offset, [len(chans), *chans], 0
    while tok == b"}" and closes[0] <= len(tree.stack):  # the braces that close it and the joints around
        closes[0] += 1
        tok = tokens.next()
    tree.add(1)
    return tok


def _parse_hierarchy(tokens, allow_nan):
    """Parse from after ``HIERARCHY`` through ``MOTION`` into a ``_Tree``; iterative, so any
    depth is fine, and linear in the text."""
    tree, src = _Tree(tokens.src), tokens.src
    tok = tokens.expect("ROOT", lambda t: _keyword(t, b"root"))
    while True:
        # tok opens a node (ROOT, JOINT or End Site, as the checks below let through)
        after, tokens.pos = tokens.pos, tokens.at
        if _quick_nodes(tokens, tree):
            tok = tokens.next()
        else:
            tokens.pos = after
            tok = _slow_node(tokens, tree, tok, allow_nan)
        if tree.stack:
            if not (_keyword(tok, b"joint") or _keyword(tok, b"end")):
                raise src.error(tokens.at, f"expected JOINT, End Site or '}}' in {tree.names[tree.stack[-1]]!r}, "
                                           f"found {_describe(tok)}")
        elif _keyword(tok, b"motion"):
            return tree
        elif not _keyword(tok, b"root"):
            raise src.error(tokens.at, f"expected ROOT or MOTION after the hierarchy, found {_describe(tok)}")


def _layout(count, code):
    """The skeleton's channel arrays (``Skeleton``'s) from each joint's channel ``count`` and
    all joints' channel codes in order (``_CODES``)."""
    n = len(count)
    start = np.zeros(n, np.int32)
    start[1:] = np.cumsum(count)[:-1]
    owner = np.repeat(np.arange(n), count)
    col = np.arange(len(code), dtype=np.int32)
    pos_cols = np.full((n, 3), -1, np.int32)
    rot_cols = np.full((n, 3), -1, np.int32)
    rot_axes = np.full((n, 3), -1, np.int32)
    is_pos = code < 3
    pos_cols[owner[is_pos], code[is_pos]] = col[is_pos]
    rot = np.flatnonzero(~is_pos)
    rank = np.arange(len(rot)) - np.searchsorted(owner[rot], owner[rot])  # the joint's first, second, third rotation
    rot_cols[owner[rot], rank], rot_axes[owner[rot], rank] = col[rot], code[rot] - 3
    return start, count, pos_cols, rot_cols, rot_axes


def _header_value(src, pos, pattern, what):
    """Match ``pattern`` at the next non-blank of ``src`` after ``pos``; return (value token, its pos, end)."""
    data = src.data
    pos = _SPACES.match(data, pos).end()
    m = pattern.match(data, pos)
    if m is None:
        found = _TOKEN.match(data, pos)
        src.reached(pos, found.end() if found else pos)
        raise src.error(pos, f"expected '{what}', found {_describe(found.group() if found else b'')}")
    value = _WORD.match(data, m.end())
    src.reached(value.start(), value.end())
    return value.group(), m.end(), value.end()


class _Header(NamedTuple):
    """What precedes the frame rows: the skeleton, the frame time (and its text), the header's
    frame count and its byte offset, and the byte offset where the rows start."""

    skeleton: Skeleton
    frame_time: float
    frame_time_text: str
    n_header: int
    frames_at: int
    rows_at: int


def _header(src, allow_nan):
    """Parse ``src`` from its start through the ``Frame Time:`` line."""
    data = src.data
    tokens = _Tokens(src, 3 if data[:3] == b"\xef\xbb\xbf" else 0)
    tokens.expect("HIERARCHY", lambda t: _keyword(t, b"hierarchy"))
    skeleton = _parse_hierarchy(tokens, allow_nan).skeleton()
    text, frames_at, end = _header_value(src, tokens.pos, _FRAMES, "Frames:")
    found = _describe(text) if text else "nothing"
    if not _COUNT.fullmatch(text):
        raise src.error(frames_at, f"expected a whole number of frames after 'Frames:', found {found}")
    n_header = int(text)
    text, at, end = _header_value(src, end, _FRAME_TIME, "Frame Time:")
    found = _describe(text) if text else "nothing"
    if not _NUMBER.fullmatch(text) or not FRAME_TIME[0] <= float(text) <= FRAME_TIME[1]:
        raise src.error(at, f"expected a positive frame time in seconds ({FRAME_TIME[0]:g} to {FRAME_TIME[1]:g}) "
                            f"after 'Frame Time:', found {found}")
    rows_at = _REST_OF_LINE.match(data, end).end()  # rows start on the next line
    return _Header(skeleton, float(text), text.decode(), n_header, frames_at, rows_at)


def parse(data, path="<bytes>", strict=False, allow_nan=False):
    """Parse BVH ``data`` (bytes). ``path`` names the source in messages. Returns a ``Motion``."""
    src = _Source(data if isinstance(data, bytes) else bytes(data), path)  # (bytes end in a NUL the parser relies on)
    head = _header(src, allow_nan)
    values, partial, _ = _parse_rows(src, head.rows_at, head.skeleton.n_channels, allow_nan)
    notes = _row_notes(src.where(partial) if partial is not None else None, len(values), head, src, strict)
    for note in notes:
        warnings.warn(note, BVHWarning, stacklevel=3)
    return Motion(head.skeleton, values, head.frame_time, head.frame_time_text, source=str(path), warnings=tuple(notes))


def _row_notes(partial, n_rows, head, src, strict):
    """Warning texts (errors with ``strict``) for a cut-off last row (``partial``: its
    ``path:line:col`` or None) and for a row count other than the header's."""
    notes = []
    if partial is not None:
        message = f"{partial}: the last frame row is incomplete"
        if strict:
            raise BVHParseError(message)
        notes.append(message + "; it was dropped")
    if n_rows != head.n_header:
        message = f"{src.where(head.frames_at)}: the header says Frames: {head.n_header} but {n_rows} complete rows follow"
        if n_rows == 0 or strict:
            raise BVHParseError(message)
        notes.append(message + f"; read {n_rows}")
    return notes


def _parse_rows(src, lo, n_cols, allow_nan, last=True, hi=None, room=None, rows_per_byte=None):
    """Frame rows from byte ``lo`` to ``hi`` (a line start, or the end: the default). Returns
    ``(values (F, n_cols), partial, breaks)``: ``partial``, the byte offset of a cut-off last row
    (dropped; only when ``last``, the data being the file's end) or None; ``breaks``, the line
    breaks from ``lo`` to ``hi``. ``room(R)``: an array of at least R rows to parse into (``values``
    is its first F; one asked for more keeps the rows of the one before), for a reader that parses
    each block straight into its clip; default a fresh one. ``rows_per_byte`` (with ``room``): the
    rows a byte of the file held so far, from which the last chunk's rows are estimated rather than
    counted (a second pass over the bytes; where they run short the rest is counted and read on).
    """
    data = src.data
    buf = np.frombuffer(data, np.uint8)
    buf.flags.writeable = False  # bytes or a bytearray: one compiled form of the kernels
    hi = len(data) if hi is None else hi
    threads = numba.get_num_threads()
    n_chunks = 1 if threads == 1 else max(1, min(8 * threads, (hi - lo) // _CHUNK_BYTES))
    bounds = np.empty(n_chunks + 1, np.int64)
    bvh_text.line_bounds(bounds, buf, lo, hi)
    lines = np.empty(n_chunks, np.int64)
    counted = n_chunks - (rows_per_byte is not None)
    if counted:
        bvh_text.count_lines(lines[:counted], buf, bounds[:counted + 1])
    if counted < n_chunks:
        lines[-1] = int((hi - bounds[-2]) * rows_per_byte * 1.02) + 64
    if n_cols:  # a row takes two bytes a value (and one slot for a cut-off row): blank lines reserve nothing
        np.minimum(lines, (np.diff(bounds) + 1) // (2 * n_cols) + 1, out=lines)
    first_row = np.concatenate(([0], np.cumsum(lines)[:-1]))
    n_slots = int(lines.sum())
    values = np.empty((n_slots, n_cols)) if room is None else room(n_slots)[:n_slots]
    flags = np.zeros(values.shape, np.uint8)
    status, err_pos, outside_pos, slow, rows, breaks = (np.empty(n_chunks, np.int64) for _ in range(6))
    bvh_text.parse_rows(values, flags, status, err_pos, outside_pos, slow, rows, breaks, buf, bounds, first_row, LIMIT)
    partial = None
    for t in np.flatnonzero(status == bvh_text.TOO_FEW):
        if last and _TRAILING_SPACE.match(data, int(err_pos[t])):  # nothing after it: a cut-off last row
            partial = int(err_pos[t])
            status[t] = bvh_text.OK
    full = status[-1] == bvh_text.FULL  # only the estimated last chunk runs out of rows: read on below
    if full:
        status[-1] = bvh_text.OK
    if n_cols == 0 and rows.any():
        raise src.error(lo, "a skeleton without channels cannot have frame rows")
    n_rows = int(rows.sum())
    if n_rows != len(values):
        bvh_text.compact_rows(values, flags, first_row, rows)
        values, flags = values[:n_rows], flags[:n_rows]
    problems = []  # (byte offset, message): the first malformed row and the first value out of range
    bad = np.flatnonzero(status != bvh_text.OK)
    if bad.size:
        p, kind = int(err_pos[bad[0]]), status[bad[0]]
        if kind == bvh_text.BAD_TOKEN:
            problems.append((p, f"expected a number, found {_describe(_TOKEN.match(data, p).group())}"))
        else:
            line_start = max(data.rfind(b"\n", 0, p), data.rfind(b"\r", 0, p)) + 1
            found = "more" if kind == bvh_text.TOO_MANY else len(data[line_start:p].split())
            problems.append((p, f"expected {n_cols} values on a frame row, found {found}"))
    outside = outside_pos[outside_pos >= 0].tolist()
    if slow.any():
        outside.append(bvh_text.convert_slow(values, flags, buf, LIMIT))
        outside = [p for p in outside if p >= 0]
    if outside and not allow_nan:
        p = min(outside)
        problems.append((p, f"expected a finite number within +-{LIMIT:g}, found {_describe(_TOKEN.match(data, p).group())} {KEEP}"))
    if problems:
        raise src.error(*min(problems))
    if full:  # the rest counted, its rows after these (whatever it holds comes after all of the above)
        rest, partial, more = _parse_rows(src, int(err_pos[-1]), n_cols, allow_nan, last, hi, lambda r: room(n_rows + r)[n_rows:])
        n_rows += len(rest)
        return room(n_rows)[:n_rows], partial, int(breaks.sum()) + more
    return values, partial, int(breaks.sum())
