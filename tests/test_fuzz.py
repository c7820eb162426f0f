"""Property-based fuzzing: mutated real files either load or raise BVHParseError, quickly."""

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
    return b"".join(pieces)


OPS = st.lists(st.tuples(st.sampled_from(["delete", "duplicate", "swap", "cut", "byte", "lines"]),
                         st.floats(0, 1), st.floats(0, 1)), min_size=1, max_size=4)


@settings(max_examples=300, deadline=2000, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.sampled_from(range(len(SEEDS))), ops=OPS)
def test_mutated_real_files_load_or_raise_parse_errors(seed, ops):
    data = mutate(SEEDS[seed], ops)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mocap.BVHWarning)
        try:
            m = mocap.parse(data, "fuzz.bvh")
        except mocap.BVHParseError as e:
            assert re.match(r"^fuzz\.bvh:\d+:\d+: ", str(e)), str(e)
            return
    assert m.channels.shape == (m.n_frames, m.skeleton.n_channels)
    assert np.isfinite(m.channels).all()
    m.fk()
