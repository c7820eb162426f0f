"""The shortest round-trip formatter: exactly Python's ``repr`` text (``.0`` dropped) for every kind of double."""

import numpy as np

from mocap.kernels import bvh_format


def repr_text(values):
    """The writer's spelling, from Python: ``repr`` with a trailing ``.0`` dropped."""
    return [t[:-2] if t.endswith(".0") else t for t in map(repr, values.tolist())]


def formatted(values, rows_per_block=1000, plain=False):
    values = np.ascontiguousarray(values, np.float64).reshape(-1, 1)
    n_blocks = -(-len(values) // rows_per_block)
    out = np.empty((n_blocks, rows_per_block * (bvh_format.VALUE_BYTES + 1)), np.uint8)
    ends = np.empty(n_blocks, np.int64)
    (bvh_format.format_rows.py_func if plain else bvh_format.format_rows)(out, ends, values, rows_per_block)
    return b"".join(out[b, :ends[b]].tobytes() for b in range(n_blocks)).decode("ascii").split("\n")[:-1]


def sample(n, seed=0):
    """``n`` doubles of every kind, deterministic: edge values, bit patterns, subnormals, powers of
    2 and 10 and their neighbours, short decimals, integers."""
    rng = np.random.default_rng(seed)
    edges = [0.0, -0.0, 0.1 + 0.2, 5e-324, -5e-324, 1.7976931348623157e308, 2.2250738585072014e-308,
             2.225073858507201e-308, np.nan, -np.nan, np.inf, -np.inf, 1e16, 9999999999999998.0, 1e-4, 1e-5,
             9.999999999999999e-5, 1e22, 1e23, 2.0**53, 2.0**53 + 2, 2.0**54 + 4, 0.5, 123456.789, 1e-7, 6e-8]
    powers = np.concatenate([10.0 ** np.arange(-323, 309), np.ldexp(1.0, np.arange(-1074, 1024))])
    neighbours = np.concatenate([np.nextafter(powers, np.inf), np.nextafter(powers, -np.inf)])
    k = n // 6
    digits, places = rng.integers(1, 18, k), 10.0 ** rng.integers(0, 8, k)
    decimals = rng.integers(1, 10**digits, dtype=np.int64) / 10.0 ** rng.integers(0, 23, k)
    parts = [edges, powers, neighbours,
             rng.integers(0, 2**64, 2 * k, dtype=np.uint64).view(np.float64),
             rng.integers(0, 2**52, k // 2, dtype=np.uint64).view(np.float64),  # subnormals
             decimals * rng.choice([-1.0, 1.0], k),
             rng.integers(-2**62, 2**62, k // 2).astype(np.float64),
             np.rint(rng.normal(size=k) * 100 * places) / places]  # the few decimals of mocap
    return np.concatenate(parts)[:n]


def test_a_million_doubles_are_written_as_repr_writes_them():
    values = sample(1_000_000)
    got, want = formatted(values), repr_text(values)
    bad = [(v, g, w) for v, g, w in zip(values.tolist(), got, want) if g != w]
    assert len(got) == len(values) and not bad, bad[:5]


def test_jitted_and_plain_agree():
    values = sample(3000, seed=1)
    assert formatted(values, rows_per_block=7, plain=True) == formatted(values, rows_per_block=7) == repr_text(values)


def test_rows_are_space_separated_lines_in_blocks():
    values = np.arange(12.0).reshape(4, 3) - 5.5
    for per_block in (1, 3, 4):
        n_blocks = -(-4 // per_block)
        out = np.empty((n_blocks, per_block * (3 * bvh_format.VALUE_BYTES + 1)), np.uint8)
        ends = np.empty(n_blocks, np.int64)
        bvh_format.format_rows(out, ends, values, per_block)
        text = b"".join(out[b, :ends[b]].tobytes() for b in range(n_blocks)).decode()
        assert text == "-5.5 -4.5 -3.5\n-2.5 -1.5 -0.5\n0.5 1.5 2.5\n3.5 4.5 5.5\n"
    out = np.empty((2, 1), np.uint8)
    ends = np.empty(2, np.int64)
    bvh_format.format_rows(out, ends, np.empty((2, 0)), 1)  # no channels: empty lines
    assert list(ends) == [1, 1] and out[:, 0].tolist() == [10, 10]


def test_count_outside_counts_nan_infinite_and_beyond_the_limit():
    values = np.array([[0.0, -1e12, 1e12, np.nextafter(1e12, np.inf)], [np.nan, -np.inf, np.inf, -2e12]])
    assert bvh_format.count_outside(values, 1e12) == 5
    assert bvh_format.count_outside(values[:, ::2], 1e12) == 2  # a strided view
    assert bvh_format.count_outside(np.empty((0, 3)), 1e12) == 0
