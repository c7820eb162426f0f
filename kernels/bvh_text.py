"""Parse the MOTION block of a BVH file: whitespace-separated decimal numbers, one frame per line.

The bytes are scanned in parallel chunks that start at line boundaries: a first pass counts the
rows of each chunk (so nothing is allocated from the header's frame count), a second parses them
into a preallocated ``(rows, n_cols)`` float64 array.

Numbers are parsed exactly: a decimal with at most 19 significant digits and a power of ten
within 1e+-22 is converted by one correctly rounded IEEE multiply or divide (Clinger's fast
path), which gives the same float64 as Python's ``float()``. Any other number is flagged *slow*
in ``flags`` and its byte offset stored in place of its value, for the caller to convert with
``float()``. ``nan``/``inf`` spellings are parsed and flagged *nonfinite*.

Line breaks are LF, CR or CRLF; blanks are space, tab, VT and FF. Blank lines are skipped.
"""

import numpy as np

from kernels.jit import exact_kernel, prange

# Per-chunk status codes.
OK = 0
BAD_TOKEN = 1  # at err_pos: not a number
TOO_MANY = 2  # at err_pos: the first value past n_cols
TOO_FEW = 3  # at err_pos: the end of a row short of n_cols
PARTIAL_LAST = 4  # the last row is short; err_pos is where it ends, it is not stored

# Values of ``flags``.
FLAG_SLOW = 1
FLAG_NONFINITE = 2

_POW10 = np.array([10.0**e for e in range(23)])  # all exact in float64
_MAX_EXACT = np.uint64(2**53)
_MAX_DIGITS = 19  # a uint64 holds any 19-digit mantissa


@exact_kernel
def _is_blank(b):
    return b == 32 or b == 9 or b == 11 or b == 12


@exact_kernel
def _is_break(b):
    return b == 10 or b == 13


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


_NAN = np.frombuffer(b"nan", np.uint8).copy()
_INF = np.frombuffer(b"inf", np.uint8).copy()
_INFINITY = np.frombuffer(b"infinity", np.uint8).copy()


@exact_kernel
def parse_number(buf, i, hi):
    """Parse the token starting at ``buf[i]`` (not a blank or a break).

    Returns ``(value, end, kind)``: kind 0 = exact value, 1 = slow (valid but outside the fast
    path), 2 = nan/inf, 3 = not a number. ``end`` is the index after the token (always past
    at least one byte, and at the next blank or break when kind is 3).
    """
    start = i
    negative = False
    if buf[i] == 45 or buf[i] == 43:  # - +
        negative = buf[i] == 45
        i += 1
    mantissa = np.uint64(0)
    n_sig = 0  # significant digits kept in mantissa
    n_digits = 0
    exp10 = 0
    slow = False
    while i < hi and 48 <= buf[i] <= 57:
        d = buf[i] - 48
        if n_sig < _MAX_DIGITS:
            if n_sig > 0 or d != 0:
                mantissa = mantissa * np.uint64(10) + np.uint64(d)
                n_sig += 1
        else:
            slow = True
        n_digits += 1
        i += 1
    if i < hi and buf[i] == 46:  # .
        i += 1
        while i < hi and 48 <= buf[i] <= 57:
            d = buf[i] - 48
            if n_sig < _MAX_DIGITS:
                if n_sig > 0 or d != 0:
                    mantissa = mantissa * np.uint64(10) + np.uint64(d)
                    n_sig += 1
                exp10 -= 1
            else:
                slow = True
            n_digits += 1
            i += 1
    kind = 0
    value = 0.0
    if n_digits == 0:
        n = _match_word(buf, i, hi, _INFINITY)
        if n == 0:
            n = _match_word(buf, i, hi, _INF)
        if n > 0:
            value = np.inf
        else:
            n = _match_word(buf, i, hi, _NAN)
            value = np.nan
        i += n
        kind = 2 if n > 0 else 3
    elif i < hi and (buf[i] == 101 or buf[i] == 69):  # e E
        i += 1
        exp_negative = False
        if i < hi and (buf[i] == 45 or buf[i] == 43):
            exp_negative = buf[i] == 45
            i += 1
        exp_start = i
        e = 0
        while i < hi and 48 <= buf[i] <= 57:
            if e < 100000:
                e = e * 10 + (buf[i] - 48)
            i += 1
        if i == exp_start:
            kind = 3
        exp10 += -e if exp_negative else e
    if i < hi and not (_is_blank(buf[i]) or _is_break(buf[i])):
        kind = 3
    if kind == 3:
        i = max(i, start + 1)
        while i < hi and not (_is_blank(buf[i]) or _is_break(buf[i])):
            i += 1
        return 0.0, i, 3
    if kind == 0:
        if mantissa == 0 and not slow:
            value = 0.0
        elif slow or mantissa > _MAX_EXACT or exp10 < -22 or exp10 > 22:
            kind = 1
        elif exp10 >= 0:
            value = float(mantissa) * _POW10[exp10]
        else:
            value = float(mantissa) / _POW10[-exp10]
    return (-value if negative else value), i, kind


@exact_kernel
def line_bounds(bounds, buf, lo, hi):
    """Split ``buf[lo:hi]`` into ``len(bounds) - 1`` chunks that start at line starts.

    bounds: (T + 1,) int64 out; ``bounds[0] == lo``, ``bounds[T] == hi``, non-decreasing.
    """
    n = bounds.shape[0] - 1
    bounds[0] = lo
    for t in range(1, n):
        p = max(lo + (hi - lo) * t // n, bounds[t - 1])
        while p < hi and not (p > lo and _is_break(buf[p - 1])):
            p += 1
        bounds[t] = p
    bounds[n] = hi


@exact_kernel(parallel=True)
def count_rows(counts, buf, bounds):
    """Non-blank lines in each chunk. counts: (T,) int64 out. bounds: (T + 1,) from line_bounds."""
    for t in prange(counts.shape[0]):
        rows = 0
        has_token = False
        for i in range(bounds[t], bounds[t + 1]):
            b = buf[i]
            if _is_break(b):
                if has_token:
                    rows += 1
                has_token = False
            elif not _is_blank(b):
                has_token = True
        if has_token:
            rows += 1
        counts[t] = rows


@exact_kernel(parallel=True)
def parse_rows(values, flags, status, err_pos, nonfinite_pos, slow_count, buf, bounds, first_row, last_row):
    """Parse every chunk's rows into ``values``.

    values: (R, C) float64 out; flags: (R, C) uint8 out, zero-initialised (FLAG_SLOW, whose value
    slot holds the token's byte offset, or FLAG_NONFINITE). status, err_pos: (T,) out, the first
    problem of each chunk (a status code and a byte offset, -1 if none). nonfinite_pos: (T,) out,
    offset of the first nan/inf of the chunk or -1. slow_count: (T,) out.
    buf: (B,) uint8 file bytes. bounds: (T + 1,) chunk bounds. first_row: (T,) int64 row index of
    each chunk's first row. last_row: index of the last row of the whole block (a short last row
    is PARTIAL_LAST rather than TOO_FEW).
    """
    n_cols = values.shape[1]
    for t in prange(status.shape[0]):
        status[t] = OK
        err_pos[t] = -1
        nonfinite_pos[t] = -1
        slow_count[t] = 0
        row = first_row[t]
        i = bounds[t]
        hi = bounds[t + 1]
        col = 0
        while i <= hi:
            b = buf[i] if i < hi else 10
            if _is_blank(b):
                i += 1
            elif _is_break(b):
                if col > 0:
                    if col < n_cols:
                        status[t] = PARTIAL_LAST if row == last_row else TOO_FEW
                        err_pos[t] = i
                        break
                    row += 1
                    col = 0
                i += 1
            elif col == n_cols:
                status[t] = TOO_MANY
                err_pos[t] = i
                break
            else:
                value, end, kind = parse_number(buf, i, hi)
                if kind == 3:
                    status[t] = BAD_TOKEN
                    err_pos[t] = i
                    break
                if kind == 1:
                    value = float(i)
                    flags[row, col] = FLAG_SLOW
                    slow_count[t] += 1
                elif kind == 2:
                    flags[row, col] = FLAG_NONFINITE
                    if nonfinite_pos[t] < 0:
                        nonfinite_pos[t] = i
                values[row, col] = value
                col += 1
                i = end
