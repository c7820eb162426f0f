"""The motion-row kernels directly: exactness, chunking, and jitted against plain Python."""

import random

import numpy as np
import pytest

from mocap.kernels import bvh_text


def parse_block(text, n_cols, n_chunks, plain=False):
    buf = np.frombuffer(text, np.uint8)
    run = (lambda f: f.py_func) if plain else (lambda f: f)
    bounds = np.empty(n_chunks + 1, np.int64)
    run(bvh_text.line_bounds)(bounds, buf, 0, len(buf))
    lines = np.empty(n_chunks, np.int64)
    run(bvh_text.count_lines)(lines, buf, bounds)
    first = np.concatenate(([0], np.cumsum(lines)[:-1]))
    values = np.empty((int(lines.sum()), n_cols))
    flags = np.zeros(values.shape, np.uint8)
    status, err, outside, slow, rows, breaks = (np.empty(n_chunks, np.int64) for _ in range(6))
    run(bvh_text.parse_rows)(values, flags, status, err, outside, slow, rows, breaks, buf, bounds, first, np.inf)
    n = run(bvh_text.compact_rows)(values, flags, first, rows)
    return values[:n], flags[:n], status


def sample(seed, n_rows=60, n_cols=7):
    rnd = random.Random(seed)
    rows = []
    for _ in range(n_rows):
        rows.append([rnd.choice([repr(rnd.uniform(-1e3, 1e3)), f"{rnd.uniform(-180, 180):.6f}", str(rnd.randint(-9, 9)),
                                 f"{rnd.uniform(-1, 1):.3e}", "-0", ".5", "+2."]) for _ in range(n_cols)])
    breaks = ["\n", "\r\n", "\r", "\n\n", " \t\n"]
    text = "".join(" ".join(r) + rnd.choice(breaks) for r in rows)
    return text.encode(), rows


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("n_chunks", [1, 3, 17])
def test_rows_parse_exactly_in_any_chunking(seed, n_chunks):
    text, rows = sample(seed)
    values, flags, status = parse_block(text, 7, n_chunks)
    assert (status == bvh_text.OK).all()
    ref = np.array([[float(v) for v in r] for r in rows])
    fast = flags == 0
    assert np.array_equal(values[fast].view(np.uint64), ref[fast].view(np.uint64))
    assert (flags[~fast] == bvh_text.FLAG_SLOW).all()  # 17-digit reprs go to float()


def test_jitted_and_plain_python_agree():
    text, _ = sample(9, n_rows=12)
    a = parse_block(text, 7, 3)
    b = parse_block(text, 7, 3, plain=True)
    for x, y in zip(a, b):
        assert np.array_equal(x, y)


def test_parse_number_kinds():
    cases = {b"12.5": 0, b"-0": 0, b"1e5": 0, b"1.5E+01": 0, b"123456789012345678901": 1, b"1e400": 1,
             b"nan": 2, b"-Inf": 2, b"infinity": 2, b"1.2.3": 3, b"e5": 3, b"1e": 3, b"--1": 3, b"12a": 3}
    for token, kind in cases.items():
        buf = np.frombuffer(token + b" ", np.uint8)
        value, end, got = bvh_text.parse_number(buf, 0, len(buf))
        assert got == kind, token
        assert end == len(token)
        if kind == 0:
            assert np.float64(value).tobytes() == np.float64(float(token)).tobytes()


def test_warmup_compiles_every_kernel():
    from mocap import kernels

    kernels.warmup()


def test_slow_numbers_convert_exactly_jitted_and_plain():
    """Numbers outside the fast path (17-digit mantissas as repr writes them, long exponents,
    denormals, overflow): C's strtod in the kernel and Python's float() give the same bits."""
    rnd = random.Random(5)
    tokens = [repr(rnd.uniform(-1, 1) * 10.0 ** rnd.randint(-300, 300)) for _ in range(2000)]
    tokens += ["4.9e-324", "2.4703282292062327e-324", "1e400", "-1e400", "123456789012345678901234567890", "0." + "0" * 40 + "17"]
    text = (" ".join(tokens) + "\n").encode()
    buf = np.frombuffer(text, np.uint8)
    starts = np.array([0] + [i + 1 for i, b in enumerate(text) if b == 32], np.float64)
    want = np.array([float(t) for t in tokens])
    for convert in (bvh_text.convert_slow, bvh_text.convert_slow.py_func):
        values = starts[None].copy()
        flags = np.full(values.shape, bvh_text.FLAG_SLOW, np.uint8)
        first = convert(values, flags, buf, 1e12)
        assert np.array_equal(values[0].view(np.uint64), want.view(np.uint64))
        assert first == int(starts[np.flatnonzero(~(np.abs(want) <= 1e12))[0]])


def random_decimal(rnd):
    """A decimal of any spelling ``parse_rows`` reads: sign, 0-25 digits before and after an
    optional point (leading and trailing zeros too), an optional exponent up to 1e+-340."""
    def digits(n):
        return "".join(rnd.choice("0123456789" if rnd.random() < 0.8 else "0") for _ in range(n))

    lengths = [0, 1, 2, 3, 6, 7, 8, 9, 15, 16, 17, 18, 19, 20, 25]
    whole, fraction = digits(rnd.choice(lengths)), digits(rnd.choice(lengths))
    text = whole + ("." + fraction if fraction or rnd.random() < 0.3 else "") if whole or fraction else "0"
    exponent = rnd.choice(["", "", "", f"e{rnd.randint(-25, 25)}", f"E+{rnd.randint(0, 340)}", f"e-{rnd.randint(290, 340)}",
                           f"e{rnd.randint(-9, 9):+03d}"])
    return rnd.choice(["", "", "-", "+"]) + text + exponent


def test_random_decimals_parse_as_python_float():
    """Every value is Python's float() of its token, bit for bit, whichever path reads it (the
    fast path, the slow one through strtod, subnormals, overflow to inf, -0)."""
    rnd = random.Random(28)
    tokens = [random_decimal(rnd) for _ in range(24_000)]
    tokens[:8] = ["-0", "+1.0", ".0083333", "1.5E+01", "4.9e-324", "2.2250738585072011e-308", "123456789012345678901", "1e23"]
    text = "\n".join(" ".join(tokens[r:r + 8]) for r in range(0, len(tokens), 8)).encode() + b"\n"
    values, flags, status = parse_block(text, 8, 7)
    assert (status == bvh_text.OK).all()
    bvh_text.convert_slow(values, flags, np.frombuffer(text, np.uint8), np.inf)
    want = np.array([float(t) for t in tokens]).reshape(-1, 8)
    assert np.array_equal(values.view(np.uint64), want.view(np.uint64))


def edge_decimal(rnd):
    """A token at the rows' fast path's edges: 1-20 digits (mantissas around 2**53 and 10**19),
    a point anywhere (a bare one too) or none, up to 20 decimals, a sign or none."""
    m = rnd.choice([2**53 - 1, 2**53, 2**53 + 1, 10**15 - 1, 10**16 + rnd.randrange(10**16), 10**19 - 1, 10**19 + 7,
                    rnd.randrange(10 ** rnd.randint(1, 19)), 0])
    digits = str(m).zfill(rnd.choice([1, 1, 1, 8, 17]))
    point = rnd.randint(0, len(digits))
    text = digits[:point] + "." + digits[point:] if rnd.random() < 0.8 else digits
    return rnd.choice(["", "", "-", "+"]) + text


@pytest.mark.parametrize("n_chunks", [1, 4, 9])
def test_fast_path_edges_parse_as_python_float(n_chunks, monkeypatch):
    """The fast path's limits (19 digits, a mantissa of 2**53), every blank between values, and
    a last row without a break (read with bounds checks): Python's float(), bit for bit, jitted
    and as plain Python (which raises on a read past the end)."""
    rnd = random.Random(n_chunks)
    tokens = [edge_decimal(rnd) for _ in range(4_000)]
    blanks, breaks = [" ", "\t", "\v", "\f", "   "], ["\n", "\r\n", "\r", " \n"]
    rows = [tokens[r:r + 8] for r in range(0, len(tokens), 8)]
    text = "".join("".join(t + rnd.choice(blanks) for t in row[:-1]) + row[-1] + rnd.choice(breaks) for row in rows)
    text = text.rstrip().encode()
    want = np.array([float(t) for t in tokens]).reshape(-1, 8)
    for plain in (False, True):
        if plain:
            monkeypatch.setattr(bvh_text, "_parse_chunk", bvh_text._parse_chunk.py_func)
        values, flags, status = parse_block(text, 8, n_chunks, plain)
        assert (status == bvh_text.OK).all()
        bvh_text.convert_slow(values, flags, np.frombuffer(text, np.uint8), np.inf)
        assert np.array_equal(values.view(np.uint64), want.view(np.uint64))


@pytest.mark.parametrize("text, at", [(b"1.5 2\n3 -4\x01\n", 8), (b"1 2\n3 4.5e\n", 6), (b"1 2\n3 12a", 6), (b"1 2\n3 -", 6),
                                      (b"1 2\r\n3 .\n", 7), (b"1 2\n3 4\n5 6.5.\n", 10)])
@pytest.mark.parametrize("plain", [False, True])
def test_a_bad_token_is_found_at_its_start(text, at, plain, monkeypatch):
    """A token the fast path stops in (a control byte, an exponent without digits, a letter, a
    bare sign or point, two points), on a line with a break or the file's last: the error is at
    the token's first byte."""
    buf = np.frombuffer(text, np.uint8)
    values, flags = np.empty((4, 2)), np.zeros((4, 2), np.uint8)
    status, err, outside, slow, rows, breaks = (np.empty(1, np.int64) for _ in range(6))
    kernel = bvh_text.parse_rows
    if plain:
        monkeypatch.setattr(bvh_text, "_parse_chunk", bvh_text._parse_chunk.py_func)
        kernel = kernel.py_func
    kernel(values, flags, status, err, outside, slow, rows, breaks, buf, np.array([0, len(text)]), np.zeros(1, np.int64), np.inf)
    assert (status[0], err[0]) == (bvh_text.BAD_TOKEN, at)


def reference_lines(data):
    """Lines as ``count_lines`` counts them, from Python's own splitting (LF, CRLF, lone CR)."""
    return len(data.replace(b"\r\n", b"\n").replace(b"\r", b"\n").split(b"\n")) - (data[-1:] in (b"\n", b"\r"))


@pytest.mark.parametrize("plain", [False, True])
def test_lines_are_counted_across_blocks(plain):
    """Breaks of every kind at every offset of the 64-byte blocks ``count_lines`` reads (a CR at
    a block's end, its LF in the next), in chunks of any size."""
    rnd = random.Random(64)
    run = (lambda f: f.py_func) if plain else (lambda f: f)
    for _ in range(60 if plain else 400):
        data = bytes(rnd.choice(b"\r\n\r 0.") for _ in range(rnd.randint(1, 300)))
        for n_chunks in (1, 3):
            buf = np.frombuffer(data, np.uint8)
            bounds = np.empty(n_chunks + 1, np.int64)
            bvh_text.line_bounds(bounds, buf, 0, len(buf))
            lines = np.empty(n_chunks, np.int64)
            run(bvh_text.count_lines)(lines, buf, bounds)
            want = [reference_lines(data[a:b]) if b > a else 0 for a, b in zip(bounds[:-1], bounds[1:])]
            assert lines.tolist() == want, data


def chunk_alone(text, n_cols, cap):
    """``parse_rows``' outputs as ``_parse_chunk``, the careful row loop, alone gives them (one
    chunk of ``cap`` rows), its breaks checked against Python's own line splitting."""
    buf = np.frombuffer(text, np.uint8)
    values, flags = np.full((cap, n_cols), 7.0), np.zeros((cap, n_cols), np.uint8)
    result = bvh_text._parse_chunk(values, flags, buf, 0, len(buf), 0, cap, np.inf)
    if result[0] in (bvh_text.OK, bvh_text.FULL):  # the breaks before where it stopped (all, if it did not)
        read = text if result[0] == bvh_text.OK else text[:result[1]]
        assert result[5] == len(read.replace(b"\r\n", b"\n").replace(b"\r", b"\n").split(b"\n")) - 1, text
    return values, flags, result


def fuzz_rows(rnd, n_cols):
    """Rows of numbers of every length (1-25 bytes: the block kernel's fast path takes up to 15),
    blank runs that move them across the 64-byte blocks, and now and then a row too long or too
    short, a bad token, a blank line, an exponent, nan, a lone sign or point."""
    def token():
        r = rnd.random()
        if r < 0.02:
            return rnd.choice(["nan", "-inf", "1e5", "2.5E-3", "-", ".", "+1", "1.2.3", "4x", "--2", "1e400"])
        digits = "".join(rnd.choice("0123456789") for _ in range(rnd.randint(1, 22)))
        point = rnd.randint(0, len(digits))
        text = digits[:point] + "." + digits[point:] if rnd.random() < 0.8 else digits
        return ("-" if rnd.random() < 0.4 else "") + text
    lines = []
    for _ in range(rnd.randint(1, 12)):
        n = n_cols if rnd.random() < 0.95 else rnd.choice([n_cols - 1, n_cols + 1])
        lines.append("".join(token() + rnd.choice([" ", "\t", "    ", " " * rnd.randint(1, 70)]) for _ in range(n))
                     + rnd.choice(["\n", "\r\n", "\r", "\n\n", ""]))
    return "".join(lines).encode()


@pytest.mark.parametrize("plain", [False, True])
def test_block_kernel_gives_what_the_row_loop_gives(plain, monkeypatch):
    """``parse_rows`` (the 64-byte block kernel, the row loop from the line where it gives up)
    against ``_parse_chunk`` alone on fuzzed rows: the same values (bits), flags, status, error
    and outside offsets, slow counts, rows and breaks; valid rows and broken ones alike, and slots
    that run out (``FULL`` at the first row past them)."""
    rnd = random.Random(7 + plain)
    if plain:
        monkeypatch.setattr(bvh_text, "_parse_blocks", bvh_text._parse_blocks.py_func)
    kernel = bvh_text.parse_rows.py_func if plain else bvh_text.parse_rows
    kinds = set()
    for case in range(80 if plain else 600):
        n_cols = rnd.choice([1, 3, 7])
        text = fuzz_rows(rnd, n_cols)
        cap = len(text) // 2 + 2 if rnd.random() < 0.7 else rnd.randint(0, 6)  # ample, or rows short of the lines
        want_values, want_flags, want = chunk_alone(text, n_cols, cap)
        values, flags = np.full((cap, n_cols), 7.0), np.zeros((cap, n_cols), np.uint8)
        out = [np.empty(1, np.int64) for _ in range(6)]
        kernel(values, flags, *out, np.frombuffer(text, np.uint8), np.array([0, len(text)]), np.zeros(1, np.int64), np.inf)
        assert tuple(int(o[0]) for o in out) == want, text
        kinds.add(want[0])
        rows = want[4]
        assert np.array_equal(values[:rows].view(np.uint64), want_values[:rows].view(np.uint64)), text
        assert np.array_equal(flags[:rows], want_flags[:rows]), text
    assert kinds >= {bvh_text.OK, bvh_text.BAD_TOKEN, bvh_text.TOO_MANY, bvh_text.TOO_FEW, bvh_text.FULL}


def test_byte_blocks_jitted_and_plain_agree():
    """The masks, loads and bit counts of ``byte_blocks`` compiled (SIMD) and as plain Python."""
    import numba

    from mocap.kernels import byte_blocks as bb

    @numba.njit
    def compiled(buf, i, x):
        return bb.class_masks(buf, i), bb.load_u64(buf, i), bb.bit_count(x), bb.trailing_zeros(x)

    rnd = random.Random(3)
    buf = np.frombuffer(bytes(rnd.choice(b" \t\n\v\f\r.09-a\x00\xff") for _ in range(200)), np.uint8)
    for i in range(0, 200 - 64):
        x = np.uint64(rnd.getrandbits(64) >> rnd.randint(0, 64) << rnd.randint(0, 8) & (2**64 - 1))
        got = compiled(buf, i, x)
        assert got[0] == bb.class_masks(buf, i)
        assert (got[1], got[2], got[3]) == (bb.load_u64(buf, i), bb.bit_count(x), bb.trailing_zeros(x))
    assert bb.trailing_zeros(np.uint64(0)) == compiled(buf, 0, np.uint64(0))[3] == 64


@pytest.mark.parametrize("plain", [False, True])
def test_a_row_longer_than_the_slots_writes_nothing_past_them(plain, monkeypatch):
    """A line of many more values than the rows the caller sized (one row here): the block kernel
    gives up before writing past them (plain Python raises on such a write), and the row loop
    says where the row grew too long."""
    if plain:
        monkeypatch.setattr(bvh_text, "_parse_blocks", bvh_text._parse_blocks.py_func)
    kernel = bvh_text.parse_rows.py_func if plain else bvh_text.parse_rows
    text = b" ".join(b"%d.5" % k for k in range(200)) + b"\n"
    values, flags = np.empty((1, 2)), np.zeros((1, 2), np.uint8)
    out = [np.empty(1, np.int64) for _ in range(6)]
    kernel(values, flags, *out, np.frombuffer(text, np.uint8), np.array([0, len(text)]), np.zeros(1, np.int64), np.inf)
    assert (out[0][0], out[1][0]) == (bvh_text.TOO_MANY, text.index(b"2.5"))
    assert values.tolist() == [[0.5, 1.5]]
