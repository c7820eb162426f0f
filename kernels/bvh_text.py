"""Parse the MOTION block of a BVH file: whitespace-separated decimal numbers, one frame per line
(and, ``scan_nodes``, the usual nodes of its hierarchy; the reader reads the rest token by token).

The bytes are cut into chunks that start at line starts and parsed in parallel. A first pass
counts the lines of each chunk (64 bytes at a time, ``byte_blocks``' masks): an upper bound on its
rows (blank lines are the difference), so nothing is ever allocated from the header's frame count.
The second pass parses each chunk's rows into its slots of a ``(lines, n_cols)`` float64 array
(``_parse_blocks``: token starts and breaks from the masks, numbers converted branch-free; the
careful ``_parse_chunk`` for a chunk with an error or a row of another length); ``compact_rows``
closes the gaps that blank lines leave.

Numbers are parsed exactly: a decimal whose digits make an integer m <= 2**53 (at most 19 of
them) and whose power of ten 10**e has |e| <= 22 is one IEEE multiply or divide of m by 10**|e|
(Clinger's fast path). Both operands are exact in float64, so the operation's one correct rounding
is that of the decimal itself: the same float64 as Python's ``float()``. Any other number is flagged *slow* in ``flags`` and
its byte offset is stored in place of its value, for ``convert_slow`` (C's ``strtod``).
``nan``/``inf`` spellings, and numbers beyond ``+-limit``, are flagged *outside*.

Line breaks are LF, CR or CRLF; blanks are space, tab, VT and FF.
"""

import numpy as np
from numba import types
from numba.extending import overload

from .byte_blocks import bit_count, class_masks, load_u64, trailing_zeros
from .jit import exact_kernel, prange

# Per-chunk status codes.
OK = 0
BAD_TOKEN = 1  # at err_pos: not a number
TOO_MANY = 2  # at err_pos: the first value past n_cols
TOO_FEW = 3  # at err_pos: the end of a row short of n_cols (the caller decides if it is the last)
FULL = 4  # at err_pos: the start of a row past the chunk's slots (the rows before it parsed; the caller reads on)

# Values of ``flags``.
FLAG_SLOW = 1
FLAG_OUTSIDE = 2  # nan, inf or beyond +-limit

_U64 = np.uint64
_ALL = _U64(2**64 - 1)
_POW10 = np.array([10.0**e for e in range(23)])  # all exact in float64
_MAX_EXACT = np.uint64(2**53)
_MAX_DIGITS = 19  # a uint64 holds any 19-digit mantissa
_SPACES = np.uint64(sum(1 << b for b in b" \t\n\v\f\r"))  # bit b set for each blank or break b
_NAN = np.frombuffer(b"nan", np.uint8).copy()
_INF = np.frombuffer(b"inf", np.uint8).copy()
_INFINITY = np.frombuffer(b"infinity", np.uint8).copy()


@exact_kernel
def _is_space(b):
    """Blank or line break (space, tab, LF, VT, FF, CR)."""
    return b == 32 or 9 <= b <= 13


@exact_kernel
def _lower(b):
    return b | 32 if 65 <= b <= 90 else b


@exact_kernel
def _match_word(buf, i, hi, word):
    """Length of ``word`` (lower-case bytes) if it starts at ``buf[i]``, case-insensitively, else 0."""
    n = word.shape[0]
    if i + n > hi:
        return 0
    for t in range(n):
        if _lower(buf[i + t]) != word[t]:
            return 0
    return n


@exact_kernel
def _digits(buf, i, hi, mantissa):
    """Accumulate the decimal digits from ``buf[i]``: returns ``(mantissa, end)``.

    Wraps around past 19 digits; the caller counts digits and goes slow then.
    """
    while i < hi:
        d = np.uint64(buf[i]) - np.uint64(48)
        if d > np.uint64(9):
            break
        mantissa = mantissa * np.uint64(10) + d
        i += 1
    return mantissa, i


@exact_kernel(inline=True)
def parse_number(buf, i, hi):
    """Parse the token starting at ``buf[i]`` (not a blank or a break), any spelling.

    Returns ``(value, end, kind)``: kind 0 = exact value, 1 = slow (valid but outside the fast
    path), 2 = nan/inf, 3 = not a number. ``end`` is the index after the token (for kind 3, the
    next blank or break). ``_parse_chunk`` writes the common case out and calls this for the rest.
    """
    start = i
    negative = buf[i] == 45
    if negative or buf[i] == 43:  # - +
        i += 1
    mantissa, j = _digits(buf, i, hi, np.uint64(0))
    n_digits = j - i
    exp10 = 0
    if j < hi and buf[j] == 46:  # .
        mantissa, k = _digits(buf, j + 1, hi, mantissa)
        exp10 = j + 1 - k
        n_digits += k - j - 1
        j = k
    kind = 0
    value = 0.0
    if n_digits == 0:
        n = _match_word(buf, j, hi, _INFINITY)
        if n == 0:
            n = _match_word(buf, j, hi, _INF)
        if n > 0:
            value = np.inf
        else:
            n = _match_word(buf, j, hi, _NAN)
            value = np.nan
        j += n
        kind = 2 if n > 0 else 3
    elif j < hi and (buf[j] == 101 or buf[j] == 69):  # e E
        j += 1
        exp_negative = j < hi and buf[j] == 45
        if j < hi and (buf[j] == 45 or buf[j] == 43):
            j += 1
        e = 0
        k = j
        while k < hi and 48 <= buf[k] <= 57:
            if e < 100000:
                e = e * 10 + (buf[k] - 48)
            k += 1
        if k == j:
            kind = 3
        j = k
        exp10 += -e if exp_negative else e
    if kind == 3 or (j < hi and not _is_space(buf[j])):
        j = max(j, start + 1)
        while j < hi and not _is_space(buf[j]):
            j += 1
        return 0.0, j, 3
    if kind == 0:
        if n_digits > _MAX_DIGITS:
            kind = 1
        elif mantissa == 0:
            value = 0.0
        elif mantissa > _MAX_EXACT or exp10 < -22 or exp10 > 22:
            kind = 1
        elif exp10 >= 0:
            value = float(mantissa) * _POW10[exp10]
        else:
            value = float(mantissa) / _POW10[-exp10]
    return (-value if negative else value), j, kind


@exact_kernel
def line_bounds(bounds, buf, lo, hi):
    """Split ``buf[lo:hi]`` into ``len(bounds) - 1`` chunks that start at line starts (never
    inside a CRLF). bounds: (T + 1,) int64 out, ``bounds[0] == lo``, ``bounds[T] == hi``."""
    n = bounds.shape[0] - 1
    bounds[0] = lo
    for t in range(1, n):
        p = max(lo + (hi - lo) * t // n, bounds[t - 1])
        while p < hi and not (p > lo and (buf[p - 1] == 10 or buf[p - 1] == 13)):
            p += 1
        if p < hi and buf[p - 1] == 13 and buf[p] == 10:
            p += 1
        bounds[t] = p
    bounds[n] = hi


@exact_kernel(parallel=True)
def count_lines(counts, buf, bounds):
    """Lines in each chunk (LF, CR not before LF, an unterminated last line): at least its rows
    (the caller also bounds rows by the bytes a row needs, so blank lines cost no memory).

    counts: (T,) int64 out. bounds: (T + 1,) from line_bounds.
    """
    for t in prange(counts.shape[0]):
        a, b = bounds[t], bounds[t + 1]
        n = 0
        after_return = _U64(0)  # the byte before the block a CR
        i = a
        while i + 64 <= b:  # a mask of LFs and one of the bytes after a CR that are not LFs, 64 bytes at a time
            _, line_feeds, returns, _ = class_masks(buf, i)
            n += bit_count(line_feeds) + bit_count(((returns << _U64(1)) | after_return) & (line_feeds ^ _ALL))
            after_return = returns >> _U64(63)
            i += 64
        prev = np.uint8(13) if after_return else np.uint8(0)
        for c in buf[i:b]:  # iterating the slice (not indexing) lets LLVM vectorize
            n += (c == 10) + ((prev == 13) & (c != 10))
            prev = c
        if b > a and buf[b - 1] != 10:  # a final lone CR, or no break at all
            n += 1
        counts[t] = n


@exact_kernel
def _token(buf, i, hi):
    """``parse_number`` as a call of its own: the row loop's rare tokens, out of its way."""
    return parse_number(buf, i, hi)


@exact_kernel
def _parse_chunk(values, flags, buf, i, hi, row, row_end, limit):
    """Parse the rows of ``buf[i:hi]`` (``i`` a line start, or a row's first value) into
    ``values`` and ``flags`` from row ``row`` on, before row ``row_end``; returns ``(status,
    err_pos, outside_pos, slow_count, rows, breaks)`` as ``parse_rows`` stores them.

    A function of its own, called once a chunk (the same loop in ``parse_rows``' parallel body
    measured 1.05-1.25x slower). Numbers that start before the chunk's last break end at it or
    before: they are read without bounds checks.
    """
    n_cols = values.shape[1]
    status = OK
    err_pos = -1
    outside_pos = -1
    slow_count = 0
    first = row
    col = 0
    breaks = 0
    safe = hi  # a number that starts before the chunk's last break ends at it or before
    while safe > i and buf[safe - 1] != 10 and buf[safe - 1] != 13:
        safe -= 1
    while i < hi:
        b = buf[i]
        if b == 32 or b == 9 or b == 11 or b == 12:
            i += 1
            continue
        if b == 10 or b == 13:
            if col > 0:
                if col < n_cols:
                    status = TOO_FEW
                    err_pos = i
                    break
                row += 1
                col = 0
            if b == 13 or i == 0 or buf[i - 1] != 13:  # not the LF of a CRLF
                breaks += 1
            i += 1
            continue
        if col == n_cols:
            status = TOO_MANY
            err_pos = i
            break
        if col == 0 and row == row_end:
            status = FULL
            err_pos = i
            break
        if i < safe:
            # Fast path: [-] digits [. digits] then a blank or a break, at most 19 digits and a
            # mantissa <= 2**53: one correctly rounded division (Clinger). Anything else, and
            # the chunk's last line after its last break, goes to ``_token``. One digit loop run
            # twice (unrolled by LLVM), not a helper: numba reference-counts the buffer around an
            # inlined helper's loop (NRT_incref/decref calls), which cost this loop 18-28%.
            j = i + 1 if b == 45 else i
            k = j
            mantissa = np.uint64(0)
            n_digits = decimals = 0
            c = buf[k]
            for fraction in range(2):  # the integer's digits, then the fraction's after a point
                run = k
                while 48 <= c <= 57:
                    mantissa = mantissa * np.uint64(10) + np.uint64(c - 48)
                    k += 1
                    c = buf[k]
                n_digits += k - run
                if fraction:
                    decimals = k - run
                elif c == 46:
                    k += 1
                    c = buf[k]
                    continue
                break
            if 0 < n_digits <= _MAX_DIGITS and mantissa <= _MAX_EXACT and c <= 32 and (_SPACES >> c) & 1:
                value = float(mantissa) / _POW10[decimals]
                if b == 45:
                    value = -value
                if -limit <= value <= limit:
                    values[row, col] = value
                    col += 1
                    i = k
                    continue
        value, end, kind = _token(buf, i, hi)
        if kind == 3:
            status = BAD_TOKEN
            err_pos = i
            break
        if kind == 0 and not -limit <= value <= limit:
            kind = 2
        if kind == 1:
            value = float(i)
            flags[row, col] = FLAG_SLOW
            slow_count += 1
        elif kind == 2:
            flags[row, col] = FLAG_OUTSIDE
            if outside_pos < 0:
                outside_pos = i
        values[row, col] = value
        col += 1
        i = end
    if status == OK and col > 0:  # the chunk's end ends its last row
        if col < n_cols:
            status = TOO_FEW
            err_pos = hi
        else:
            row += 1
    return status, err_pos, outside_pos, slow_count, row - first, breaks


def _byte_masks(masks):
    """``(lo, hi)`` uint64 words of 16-byte masks, one for each set of byte indices in ``masks``."""
    words = [sum(0xFF << 8 * b for b in m) for m in masks]
    return np.array([[w & (2**64 - 1), w >> 64] for w in words], np.uint64)


_LAST = _byte_masks([range(16 - n, 16) for n in range(17)])  # the last n bytes of 16
_ABOVE = _byte_masks([range(r + 1, 16) for r in range(16)])  # the bytes after byte r
_BELOW = _byte_masks([range(r) for r in range(16)])  # the bytes before byte r
_ASCII_0 = _U64(0x3030303030303030)
_LOW_NIBBLES = _U64(0x0F0F0F0F0F0F0F0F)
_HIGH_NIBBLES = _U64(0xF0F0F0F0F0F0F0F0)
_SIXES = _U64(0x0606060606060606)
_ANOMALY = -1  # a line the block kernel leaves to ``_parse_chunk`` (any error, a row of other length, the slots full)


@exact_kernel
def _eight_digits(w):
    """The number the eight digit values (0-9) of ``w``'s bytes spell, the first byte the most
    significant (no overflow on the way: three multiplies of byte pairs, then of their pairs)."""
    w = w * _U64(10) + (w >> _U64(8))
    w = w & _U64(0x00FF00FF00FF00FF)
    w = (w * _U64(100) + (w >> _U64(16))) & _U64(0x0000FFFF0000FFFF)
    return (w & _U64(0xFFFFFFFF)) * _U64(10000) + (w >> _U64(32))


@exact_kernel
def _block_masks(buf, i, hi):
    """``(blanks, breaks, points)`` masks of ``buf[i:i + 64]`` (``class_masks``; breaks: LF or CR),
    the bytes from ``hi`` on read as blanks."""
    if i + 64 <= hi:
        blanks, line_feeds, returns, points = class_masks(buf, i)
        return blanks, line_feeds | returns, points
    blanks, breaks, points = _U64(0), _U64(0), _U64(0)
    for k in range(64):
        bit = _U64(1) << _U64(k)
        b = buf[i + k] if i + k < hi else 32
        if b == 32 or 9 <= b <= 13:
            blanks |= bit
        if b == 10 or b == 13:
            breaks |= bit
        if b == 46:
            points |= bit
    return blanks, breaks, points


@exact_kernel
def _parse_blocks(values, flags, buf, i, hi, row, cap, limit):
    """``_parse_chunk`` for the chunks with no error in them and every row ``n_cols`` long (and at
    most ``cap`` rows), 64 bytes at a time: token starts and line breaks from ``class_masks``, and
    each number of the fast path (``[-] digits [. digits]``, at most 15 bytes) read from the 16
    bytes that end at its end, branch-free: the point taken out by a shift, the digits converted
    eight at a time; the same value as ``_parse_chunk``'s (one division of the same mantissa).
    Other tokens go to ``_token``. Returns ``_parse_chunk``'s tuple, or status ``_ANOMALY`` with
    the start of the line of the first error, row of another length or value past the slots (and
    the outside offset, slow count, rows and breaks before it), for ``_parse_chunk`` to read on from.
    """
    n_cols = values.shape[1]
    out = values.reshape(values.size)
    out_flags = flags.reshape(flags.size)
    first = row * n_cols
    full = first + cap * n_cols
    outside_pos = -1
    slow_count = 0
    at = first  # the next value's slot
    line = first  # the slot of the current line's first value
    line_at = i  # where the current line starts, and the outside offset, slow count and breaks before it
    line_outside, line_slow, line_breaks, n_breaks = -1, 0, 0, 0
    blanks, breaks, points = _block_masks(buf, i, hi)
    carry = _U64(1)  # a chunk starts at a line start
    base = i
    while base < hi:
        next_blanks, next_breaks, next_points = _block_masks(buf, base + 64, hi)
        starts = (blanks ^ _ALL) & ((blanks << _U64(1)) | carry)
        carry = blanks >> _U64(63)
        if at + bit_count(starts) > full:
            return _ANOMALY, line_at, line_outside, line_slow, (line - first) // n_cols, line_breaks
        events = starts | breaks
        while events:
            k = trailing_zeros(events)
            events &= events - _U64(1)
            uk = _U64(k)
            p = base + k
            if (breaks >> uk) & _U64(1):
                if at != line and at - line != n_cols:
                    return _ANOMALY, line_at, line_outside, line_slow, (line - first) // n_cols, line_breaks
                if buf[p] == 13 or p == 0 or buf[p - 1] != 13:  # not the LF of a CRLF
                    n_breaks += 1
                line, line_at, line_outside, line_slow, line_breaks = at, p + 1, outside_pos, slow_count, n_breaks
                continue
            ahead = _U64(63) - uk  # the token's blanks and points from byte p on, over both blocks
            n = trailing_zeros((blanks >> uk) | ((next_blanks << _U64(1)) << ahead))
            if n <= 15 and p + n >= 16:
                negative = 1 if buf[p] == 45 else 0
                dots = ((points >> uk) | ((next_points << _U64(1)) << ahead)) & ((_U64(1) << _U64(n)) - _U64(1))
                point = _U64(16 - n + trailing_zeros(dots) if dots else 0)  # in the 16 bytes that end the token
                last = _U64(n - negative)  # unsigned indices: no wraparound
                digits = n - negative - (1 if dots else 0)
                lo = (load_u64(buf, p + n - 16) ^ _ASCII_0) & _LAST[last, _U64(0)]
                hi_ = (load_u64(buf, p + n - 8) ^ _ASCII_0) & _LAST[last, _U64(1)]
                below_lo, below_hi = lo & _BELOW[point, _U64(0)], hi_ & _BELOW[point, _U64(1)]
                lo = (lo & _ABOVE[point, _U64(0)]) | (below_lo << _U64(8))
                hi_ = (hi_ & _ABOVE[point, _U64(1)]) | (below_hi << _U64(8)) | (below_lo >> _U64(56))
                bad = (lo | ((lo & _LOW_NIBBLES) + _SIXES) | hi_ | ((hi_ & _LOW_NIBBLES) + _SIXES)) & _HIGH_NIBBLES
                if digits > 0 and bad == 0:
                    value = float(_eight_digits(lo) * _U64(100000000) + _eight_digits(hi_)) / _POW10[_U64(15) - point if dots else _U64(0)]
                    if negative:
                        value = -value
                    if abs(value) <= limit:  # one compare; the slots unsigned: no wraparound select
                        out[_U64(at)] = value
                        at += 1
                        continue
            value, _, kind = _token(buf, p, hi)
            if kind == 3:
                return _ANOMALY, line_at, line_outside, line_slow, (line - first) // n_cols, line_breaks
            if kind == 0 and not -limit <= value <= limit:
                kind = 2
            if kind == 1:
                value = float(p)
                out_flags[_U64(at)] = FLAG_SLOW
                slow_count += 1
            elif kind == 2:
                out_flags[_U64(at)] = FLAG_OUTSIDE
                if outside_pos < 0:
                    outside_pos = p
            out[_U64(at)] = value
            at += 1
        blanks, breaks, points = next_blanks, next_breaks, next_points
        base += 64
    if at != line and at - line != n_cols:  # the chunk's end ends its last row
        return _ANOMALY, line_at, line_outside, line_slow, (line - first) // n_cols, line_breaks
    return OK, -1, outside_pos, slow_count, (at - first) // n_cols, n_breaks


@exact_kernel(parallel=True)
def parse_rows(values, flags, status, err_pos, outside_pos, slow_count, rows, breaks, buf, bounds, first_row, limit):
    """Parse every chunk's rows into ``values``, from row ``first_row[t]`` on, before the next
    chunk's first row (the last chunk: before ``values``' end; ``FULL`` where they run out).

    values: (L, C) float64 out; flags: (L, C) uint8 out, zero-initialised (FLAG_SLOW, whose value
    slot holds the token's byte offset, or FLAG_OUTSIDE). status, err_pos: (T,) out, the first
    problem of each chunk (a status code and a byte offset, -1 if none; parsing of the chunk
    stops there). outside_pos: (T,) out, offset of the chunk's first nan, inf or number beyond
    ``+-limit`` (slow numbers are the caller's to check), or -1.
    slow_count, rows, breaks: (T,) out, slow values, rows and line breaks (LF, CRLF, lone CR: the
    lines ended) parsed in each chunk, up to its problem if any.
    buf: (B,) uint8 file bytes. bounds: (T + 1,) chunk bounds. first_row: (T,) int64 first slot.
    limit: the largest magnitude read as a number (float64).
    """
    n_chunks = status.shape[0]
    for t in prange(n_chunks):
        a, b, row = bounds[t], bounds[t + 1], first_row[t]
        cap = (first_row[t + 1] if t + 1 < n_chunks else values.shape[0]) - row
        result = _parse_blocks(values, flags, buf, a, b, row, cap, limit) if values.shape[1] else (_ANOMALY, a, -1, 0, 0, 0)
        if result[0] == _ANOMALY:  # the careful loop reads on from the line the block kernel stopped in
            _, at, outside, slow, done, lines = result
            flags[row + done:row + cap] = 0
            code, err, outside_rest, slow_rest, rows_rest, lines_rest = _parse_chunk(values, flags, buf, at, b, row + done, row + cap, limit)
            result = (code, err, outside if outside >= 0 else outside_rest, slow + slow_rest, done + rows_rest, lines + lines_rest)
        status[t], err_pos[t], outside_pos[t], slow_count[t], rows[t], breaks[t] = result


def decimal_at(buf, i):
    """The float64 nearest the decimal number that starts at ``buf[i]`` (a token ``parse_number``
    accepted, ended by a blank, a break or the end): C's ``strtod`` where jitted, Python's
    ``float()`` where not; both round correctly, so both give the same bits."""
    j = i
    while j < buf.shape[0] and not _is_space(buf[j]):
        j += 1
    return float(bytes(buf[i:j]))


_strtod = types.ExternalFunction("strtod", types.float64(types.voidptr, types.voidptr))


@overload(decimal_at, jit_options={"cache": True, "nogil": True})
def _decimal_at(buf, i):
    def impl(buf, i):  # the buffer is a Python bytes object's, which has a NUL after its end: strtod stops in it
        return _strtod(buf.ctypes.data + i, 0)
    return impl


@exact_kernel(parallel=True)
def convert_slow(values, flags, buf, limit):
    """Convert the values ``parse_rows`` flagged slow (their slots hold their byte offsets) in
    place; returns the smallest offset of one beyond ``+-limit`` (or -1)."""
    outside = np.full(values.shape[0], -1, np.int64)
    for r in prange(values.shape[0]):
        for c in range(values.shape[1]):
            if flags[r, c] == FLAG_SLOW:
                at = int(values[r, c])
                v = decimal_at(buf, at)
                values[r, c] = v
                if not -limit <= v <= limit and (outside[r] < 0 or at < outside[r]):
                    outside[r] = at
    first = -1
    for r in range(values.shape[0]):
        if outside[r] >= 0 and (first < 0 or outside[r] < first):
            first = outside[r]
    return first


@exact_kernel
def compact_rows(values, flags, first_row, rows):
    """Move each chunk's ``rows[t]`` rows from slot ``first_row[t]`` down to follow the previous
    chunk's, closing the gaps of blank lines. Returns the number of rows."""
    dst = 0
    for t in range(rows.shape[0]):
        src = first_row[t]
        for r in range(rows[t]):
            if dst != src + r:
                values[dst] = values[src + r]
                flags[dst] = flags[src + r]
            dst += 1
    return dst



# Node kinds of ``scan_nodes``.
ROOT, JOINT, END = 0, 1, 2
_ROOT = np.frombuffer(b"root", np.uint8).copy()
_JOINT = np.frombuffer(b"joint", np.uint8).copy()
_END = np.frombuffer(b"end", np.uint8).copy()
_SITE = np.frombuffer(b"site", np.uint8).copy()
_OFFSET = np.frombuffer(b"offset", np.uint8).copy()
_CHANNELS = np.frombuffer(b"channels", np.uint8).copy()
_POSITION = np.frombuffer(b"position", np.uint8).copy()
_ROTATION = np.frombuffer(b"rotation", np.uint8).copy()


@exact_kernel
def _is_blank(b):
    """Space, tab, VT or FF: a blank within a line."""
    return b == 32 or b == 9 or b == 11 or b == 12


@exact_kernel
def _skip_space(buf, i, hi):
    while i < hi and _is_space(buf[i]):
        i += 1
    return i


@exact_kernel
def _word_end(buf, i, hi, word, brace):
    """End of ``word`` at ``buf[i]`` (any case) if a blank or break follows it (or, with
    ``brace``, a ``}``), else -1."""
    n = _match_word(buf, i, hi, word)
    if n == 0 or i + n >= hi:
        return -1
    b = buf[i + n]
    return i + n if _is_space(b) or (brace and b == 125) else -1


@exact_kernel
def _number(buf, i, hi, limit):
    """``(value, end)`` of the number after the blanks at ``buf[i]``, or end -1 where there is
    none, it is beyond ``+-limit`` or no blank or break follows it."""
    j = _skip_space(buf, i, hi)
    if j == i or j >= hi:
        return 0.0, -1
    value, end, kind = parse_number(buf, j, hi)
    if kind == 1:
        value = decimal_at(buf, j)
    if kind >= 2 or end >= hi or not -limit <= value <= limit:
        return 0.0, -1
    return value, end


@exact_kernel
def _name(buf, i, hi):
    """``(start, end)`` of the joint name after the keyword that ends at ``buf[i]``: blanks, then
    up to 128 bytes without braces, to a line break or ``{`` (blanks at its end left out); (-1, i)
    where there is none such, or where nothing ends it."""
    if i >= hi or not _is_blank(buf[i]):
        return -1, i
    while i < hi and _is_blank(buf[i]):
        i += 1
    start = i
    while i < hi and buf[i] != 10 and buf[i] != 13 and buf[i] != 123:
        if buf[i] == 125:
            return -1, i
        i += 1
    end = i
    while end > start and _is_blank(buf[end - 1]):
        end -= 1
    if end == start or end - start > 128 or i >= hi:
        return -1, i
    return start, end


@exact_kernel
def _node(buf, i, hi, depth, limit, n, kinds, names, offsets, channels):
    """Scan the node at ``buf[i]`` (blanks first) into slot ``n`` of ``scan_nodes``' outputs;
    returns the end of its body, or -1 where it is not of the usual form."""
    i = _skip_space(buf, i, hi)
    j = _word_end(buf, i, hi, _END, False)
    if j >= 0:
        kind = END
        j = _skip_space(buf, j, hi)
        n_site = _match_word(buf, j, hi, _SITE)
        if depth == 0 or n_site == 0 or j + n_site >= hi or not (_is_space(buf[j + n_site]) or buf[j + n_site] == 123):
            return -1
        i = j + n_site
        names[n, 0] = names[n, 1] = -1
    else:
        kind = ROOT if _match_word(buf, i, hi, _ROOT) == 4 else JOINT if _match_word(buf, i, hi, _JOINT) == 5 else -1
        if kind < 0 or (kind == ROOT) != (depth == 0):
            return -1
        start, end = _name(buf, i + (4 if kind == ROOT else 5), hi)
        if start < 0:
            return -1
        names[n, 0], names[n, 1] = start, end
        i = end
    kinds[n] = kind
    i = _skip_space(buf, i, hi)
    if i >= hi or buf[i] != 123:  # {
        return -1
    i = _word_end(buf, _skip_space(buf, i + 1, hi), hi, _OFFSET, False)
    if i < 0:
        return -1
    for a in range(3):
        value, i = _number(buf, i, hi, limit)
        if i < 0:
            return -1
        offsets[n, a] = value
    channels[n, 0] = 0
    j = _word_end(buf, _skip_space(buf, i, hi), hi, _CHANNELS, False)
    if j >= 0 and kind != END:
        j = _skip_space(buf, j, hi)
        if j + 1 >= hi or not 48 <= buf[j] <= 54 or not (_is_space(buf[j + 1]) or buf[j + 1] == 125):
            return -1
        count = buf[j] - 48
        j += 1
        for c in range(count):
            j = _skip_space(buf, j, hi)
            axis = _lower(buf[j]) - 120 if j < hi else -1  # x y z
            if not 0 <= axis <= 2:
                return -1
            k = _word_end(buf, j + 1, hi, _POSITION, True)
            code = axis
            if k < 0:
                k = _word_end(buf, j + 1, hi, _ROTATION, True)
                code = axis + 3
            if k < 0:
                return -1
            for d in range(c):
                if channels[n, 1 + d] == code:
                    return -1
            channels[n, 1 + c] = code
            j = k
        channels[n, 0] = count
        i = j
    return i


@exact_kernel
def scan_nodes(buf, i, hi, depth, limit, kinds, names, offsets, channels, closes):
    """Scan the hierarchy's nodes of the usual form from ``buf[i]`` (a ROOT, JOINT or End Site
    keyword after blanks): a name (ROOT and JOINT: blanks, then at most 128 bytes without braces
    to a ``{`` or the line's end), ``{``, OFFSET and three numbers within ``+-limit``, then CHANNELS
    (not in End Sites) and their names (none twice), then the ``}`` that follow or else the next
    JOINT or End keyword; tokens end in blanks or breaks. ``depth``: the joints open at ``i``.

    kinds: (N,) int8 out, ROOT, JOINT or END. names: (N, 2) int64 out, where each name starts
    and ends (-1 for End Sites). offsets: (N, 3) float64 out. channels: (N, 7) int8 out, the
    count then the codes (axis + 3 for rotations). closes: (N,) int64 out, the ``}`` after each.
    Returns ``(nodes scanned, where the last one's braces end)``: it stops at the first node of
    another form, one that would close more joints than are open or an End Site not closed at
    once, at ``hi``, or when the outputs are full.
    """
    n = 0
    while n < kinds.shape[0]:
        j = _node(buf, i, hi, depth, limit, n, kinds, names, offsets, channels)
        if j < 0:
            break
        k = _skip_space(buf, j, hi)
        c = 0
        while k < hi and buf[k] == 125:  # }
            c += 1
            j = k + 1
            k = _skip_space(buf, j, hi)
        if c > depth + 1 or (kinds[n] == END and c == 0):
            break
        if c == 0 and _word_end(buf, k, hi, _JOINT, False) < 0 and _word_end(buf, k, hi, _END, False) < 0:
            break  # the body goes on (a second OFFSET, CHANNELS first, an error): token by token
        closes[n] = c
        depth += 1 - c
        i = j
        n += 1
    return n, i
