"""Property-based fuzzing: mutated real files, hostile ones included (long digit runs, floods of
line breaks, values beyond float64, a hierarchy on one line), either load or raise a one-line
BVHParseError with a location (``tests/fuzz_long.py`` runs the same mutations 100k times)."""

import re
import warnings

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import mocap
from conftest import DATA
from mocap.cli import sample_path


def _head(path, rows):
    """A real file cut after ``rows`` frame rows (header count fixed to match)."""
    text = path.read_bytes()
    start = text.index(b"Frame Time")
    lines = re.split(rb"(?<=\n)", text[start:])
    body = text[:start] + b"".join(lines[: rows + 1])
    return re.sub(rb"Frames:\s*\d+", b"Frames: %d" % rows, body)


SEEDS = [_head(sample_path(), 3), _head(DATA / "pybvh_test2_yxz.bvh", 2), _head(DATA / "pymo_av-8walk-meredith-hvha-rep1.bvh", 2)]
PIECE = re.compile(rb"\s+|[^\s]+")


def mutate(data, ops):
    pieces = PIECE.findall(data)
    for kind, a, b in ops:
        if not pieces:
            break
        i, j = int(a * len(pieces)) % len(pieces), int(b * len(pieces)) % len(pieces)
        if kind == "delete":
            del pieces[i]
        elif kind == "duplicate":
            pieces.insert(i, pieces[j])
        elif kind == "swap":
            pieces[i], pieces[j] = pieces[j], pieces[i]
        elif kind == "cut":
            pieces = pieces[:i]
        elif kind == "byte":
            pieces[i] = pieces[i][: len(pieces[i]) // 2] + bytes([int(b * 255)]) + pieces[i][len(pieces[i]) // 2 + 1:]
        elif kind == "lines":
            lines = re.split(rb"(?<=\n)", b"".join(pieces))
            i, j = int(a * len(lines)) % len(lines), int(b * len(lines)) % len(lines)
            lines.insert(i, lines[j]) if a < 0.5 else lines.pop(i)
            pieces = PIECE.findall(b"".join(lines))
        elif kind == "digits":  # a long digit run, maybe ending in a stray byte (regex backtracking)
            pieces[i] = b"1" * int(1 + b * 200_000) + (b"x" if a < 0.5 else b"")
        elif kind == "huge":  # a value beyond float64 or LIMIT, or a count beyond int64
            pieces[i] = [b"1e308", b"-1e13", b"9" * 5000, b"1e999", b"4.9e-324"][int(b * 5) % 5]
        elif kind == "blanks":  # a flood of line breaks (arrays sized from lines)
            pieces.insert(i, [b"\n", b"\r", b"\r\n", b" \n"][int(b * 4) % 4] * int(1 + b * 300_000))
        elif kind == "oneline":  # every line break gone (names scanned per joint)
            pieces = PIECE.findall(re.sub(rb"[\r\n]+", b" ", b"".join(pieces)))
    return b"".join(pieces)


KINDS = ["delete", "duplicate", "swap", "cut", "byte", "lines", "digits", "huge", "blanks", "oneline"]
OPS = st.lists(st.tuples(st.sampled_from(KINDS),
                         st.floats(0, 1), st.floats(0, 1)), min_size=1, max_size=4)


def check(data):
    """Parse ``data``: it loads with finite channels and finite FK, or raises a one-line
    ``BVHParseError`` of at most 300 characters that starts with ``fuzz.bvh:line:col:``.
    Returns ``"loaded"`` or ``"refused"``; anything else fails."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mocap.BVHWarning)
        try:
            m = mocap.parse(data, "fuzz.bvh")
        except mocap.BVHParseError as e:
            message = str(e)
            assert re.match(r"^fuzz\.bvh:\d+:\d+: ", message) and "\n" not in message and len(message) <= 300, message[:400]
            return "refused"
    assert m.channels.shape == (m.n_frames, m.skeleton.n_channels)
    assert np.isfinite(m.channels).all()
    assert np.isfinite(m.fk().positions).all()
    return "loaded"


@settings(max_examples=300, deadline=2000, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.sampled_from(range(len(SEEDS))), ops=OPS)
def test_mutated_real_files_load_or_raise_parse_errors(seed, ops):
    check(mutate(SEEDS[seed], ops))
