"""The BVH reader on real files, on every quirk real files have, and on every defect."""

import math
import random
import re
import warnings

import numpy as np
import pytest

import mocap
from bvh_samples import BASE, BASE_ROWS, where, with_rows
from conftest import CLIPS, SHARED, load_quiet

HEADER_END = BASE.index("1 2 3 10")


def parse(text, **kw):
    data = text.encode("utf-8") if isinstance(text, str) else text
    return mocap.parse(data, "t.bvh", **kw)


def bits(a):
    return np.ascontiguousarray(a).view(np.uint64)


# -- real files ------------------------------------------------------------------------------

def test_every_real_clip_loads_with_its_layout(clip):
    sk = clip.skeleton
    assert clip.channels.shape == (clip.n_frames, sk.n_channels) and clip.n_frames > 0
    assert sk.parents[0] == -1 and np.all(sk.parents < np.arange(sk.n_joints))
    cols = np.concatenate([sk.pos_cols[sk.pos_cols >= 0], sk.rot_cols[sk.rot_cols >= 0]])
    assert sorted(cols) == list(range(sk.n_channels))  # every column is one channel
    assert np.isfinite(clip.channels).all()


def test_boxing_header_disagreement_warns_and_reads_all_rows():
    path = next(p for p in CLIPS if p.name == "assimp_boxing-toes.bvh")
    with pytest.warns(mocap.BVHWarning, match=r"Frames: 3069 but 3070 complete rows"):
        m = mocap.load(path)
    assert m.n_frames == 3070
    with pytest.raises(mocap.BVHParseError, match=r"assimp_boxing-toes.bvh:\d+:\d+: .*3069.*3070"):
        mocap.load(path, strict=True)


def test_boxing_rows_equal_pythons_float():
    path = next(p for p in CLIPS if p.name == "assimp_boxing-toes.bvh")
    m = load_quiet(path)
    text = path.read_text()
    rows = text[text.index("Frame Time"):].splitlines()[1:]
    ref = np.array([[float(v) for v in r.split()] for r in rows if r.strip()])
    assert np.array_equal(bits(m.channels), bits(ref))


def test_corpus_quirks_are_present_in_the_test_files():
    """The bundled and tests/data files alone cover the text quirks the reader must survive."""
    raw = {p.name: p.read_bytes() for p in CLIPS}
    assert any(b"\r\n" in d and re.search(rb"[^\r]\n", d) for d in raw.values())  # mixed CRLF/LF
    assert any(not d.endswith(b"\n") for d in raw.values())  # no final newline
    assert any(b"Frame Time: .0083333" in d for d in raw.values())
    assert any(b"_End" in d for d in raw.values())


def test_real_joints_named_like_end_sites_stay_joints():
    m = load_quiet(next(p for p in CLIPS if p.name.startswith("pymo_")))
    sk = m.skeleton
    i = sk.index("LeftHand_End")
    assert not sk.end_site[i] and sk.channel_count[i] == 3
    assert sk.end_site[sk.index("LeftHand_End{end}")]


@pytest.mark.skipif(not SHARED.exists(), reason="../shared/data/bvh is not present")
def test_six_channel_joints_do_not_double_bone_lengths():
    """Bandai files carry position channels on every joint: they replace the OFFSET."""
    for path in SHARED.glob("bandai*.bvh"):
        m = mocap.load(path)
        sk = m.skeleton
        assert (sk.channel_count[~sk.end_site] == 6).all()
        p = m.fk().positions
        j = np.arange(2, sk.n_joints)  # below Hips, whose position channels carry the trajectory
        lengths = np.linalg.norm(p[:, j] - p[:, sk.parents[j]], axis=-1)
        np.testing.assert_allclose(lengths, np.broadcast_to(np.linalg.norm(sk.offsets[j], axis=1), lengths.shape),
                                   rtol=1e-5, atol=1e-5)


# -- quirks ----------------------------------------------------------------------------------

def _reindent(text, fn):
    return "\n".join(fn(line) for line in text.split("\n"))


QUIRKS = {
    "crlf": lambda t: t.replace("\n", "\r\n"),
    "cr only": lambda t: t.replace("\n", "\r"),
    "mixed breaks": lambda t: "".join(line + ("\r\n" if i % 2 else "\n") for i, line in enumerate(t.split("\n")[:-1])),
    "bom": lambda t: "\ufeff" + t,
    "tabs after keywords": lambda t: t[:HEADER_END].replace(" ", "\t") + t[HEADER_END:].replace(" ", "\t"),
    "runs of blanks": lambda t: t.replace(" ", "  \t  "),
    "trailing blanks": lambda t: _reindent(t, lambda line: line + " \t "),
    "blank lines": lambda t: t.replace("\n", "\n\n  \n"),
    "no indentation": lambda t: _reindent(t, str.strip),
    "no final newline": lambda t: t.rstrip("\n"),
    "Frame Time:0.0083333": lambda t: t.replace("Frame Time: ", "Frame Time:"),
    "Frame time": lambda t: t.replace("Frame Time", "Frame time"),
    "tab after Frames": lambda t: t.replace("Frames: ", "Frames:\t"),
    "lower-case keywords": lambda t: t[:HEADER_END].lower().replace("hips", "Hips").replace("spine", "Spine")
    .replace("leftleg", "LeftLeg") + t[HEADER_END:],
    "number spellings": lambda t: t.replace("\n1 2 3 10", "\n+1.0 2e0 0.3E+01 1.0E+01").replace(" 0 0 0 5", " -0 .0 0. 5"),
    "brace on the name line": lambda t: t.replace("Spine\n\t{", "Spine {").replace("Site\n\t\t{", "Site{"),
}


@pytest.mark.parametrize("name", QUIRKS)
def test_quirk_is_read_like_the_plain_file(name):
    m = parse(QUIRKS[name](BASE))
    base = parse(BASE)
    assert m.skeleton.names == base.skeleton.names
    np.testing.assert_array_equal(m.skeleton.offsets, base.skeleton.offsets)
    np.testing.assert_array_equal(m.channels, np.array(BASE_ROWS, float))
    np.testing.assert_array_equal(m.fk().positions, base.fk().positions)


def test_negative_zero_keeps_its_sign():
    m = parse(BASE.replace("\n1 2 3 10", "\n-0 2 3 10"))
    assert math.copysign(1, m.channels[0, 0]) == -1


def test_names_with_punctuation_and_non_ascii_letters():
    text = BASE.replace("ROOT Hips", "ROOT mixamorig:Hips").replace("JOINT Spine", "JOINT Left.Up-Leg").replace(
        "JOINT LeftLeg", "JOINT Épaule gauche")
    sk = parse(text).skeleton
    assert sk.names[:2] == ("mixamorig:Hips", "Left.Up-Leg") and "Épaule gauche" in sk.names
    assert sk.index("Left.Up-Leg{end}") == 2


def test_channels_0_joints_and_leaf_joints_without_end_site():
    text = BASE.replace("CHANNELS 3 Zrotation Yrotation Xrotation", "CHANNELS 0").replace(
        "\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 -4 0\n\t\t}\n", "")
    text = with_rows(text, [r[:9] for r in BASE_ROWS])
    m = parse(text)
    sk = m.skeleton
    assert m.channels.shape == (2, 9)
    assert sk.channel_count[sk.index("Spine")] == 0 and sk.rotation_order(sk.index("Spine")) == ""
    assert sk.children(sk.index("LeftLeg")).size == 0
    # Spine has no channels: it only carries its OFFSET, rotated by the root.
    p = m.fk(joints=["Spine"]).positions
    assert np.allclose(np.linalg.norm(p[:, 1] - p[:, 0], axis=1), 5.0)


def test_any_channel_order_and_interleaving():
    """Rotation-first roots, positions interleaved with rotations, 6 channels on a joint."""
    text = BASE.replace("CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation",
                        "CHANNELS 6 Zrotation Xposition Yrotation Yposition Xrotation Zposition")
    text = with_rows(text, [[r[3], r[0], r[4], r[1], r[5], r[2]] + r[6:] for r in BASE_ROWS])
    np.testing.assert_allclose(parse(text).fk().positions, parse(BASE).fk().positions, atol=1e-12)
    # Position channels on a non-root joint equal to its OFFSET change nothing.
    six = BASE.replace("\t\tCHANNELS 3 Zrotation Yrotation Xrotation", "\t\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation")
    six = with_rows(six, [r[:6] + [0, 5, 0] + r[6:] for r in BASE_ROWS])
    np.testing.assert_allclose(parse(six).fk().positions, parse(BASE).fk().positions, atol=1e-12)


def test_several_roots():
    second = BASE[BASE.index("ROOT Hips"):BASE.index("MOTION")].replace("Hips", "Prop").replace("Spine", "PropA").replace(
        "LeftLeg", "PropB")
    text = BASE.replace("MOTION", second + "MOTION")
    text = with_rows(text, [r + r for r in BASE_ROWS])
    m = parse(text)
    assert list(np.flatnonzero(m.skeleton.parents < 0)) == [0, 5]
    p = m.fk().positions
    np.testing.assert_allclose(p[:, 5:], p[:, :5])


def test_exact_values_on_every_spelling():
    rnd = random.Random(3)
    values = []
    for _ in range(3000):
        x = rnd.uniform(-1e3, 1e3) * 10.0 ** rnd.randint(-30, 30)
        values.append(rnd.choice([repr(x), f"{x:.3f}", f"{x:.9e}", f"{x:.25g}", f"{x:.0f}", f"{x:+.4E}"]))
    values += ["1e-400", "4.9e-324", "2.2250738585072014e-308", "179769313486231570" + "0" * 291, "0." + "0" * 30 + "1",
               "9007199254740993", "123456789012345678901234567890", "0.1000000000000000055511151231257827"]
    values += ["0"] * (-len(values) % 12)
    rows = [values[i:i + 12] for i in range(0, len(values), 12)]
    m = parse(with_rows(BASE, rows), allow_nan=True)  # (beyond LIMIT too: kept as read)
    assert np.array_equal(bits(m.channels), bits(np.array([[float(v) for v in r] for r in rows])))


def test_many_chunks_and_an_error_deep_in_them():
    text = with_rows(BASE, [BASE_ROWS[i % 2] for i in range(40000)])
    m = parse(text)
    assert m.n_frames == 40000 and np.array_equal(m.channels[1::2], np.tile(BASE_ROWS[1], (20000, 1)))
    lines = text.split("\n")
    lines[-300] = lines[-300].replace(" 90 ", " 9O ")
    bad = "\n".join(lines)
    line, col = where(bad, "9O")
    with pytest.raises(mocap.BVHParseError, match=rf"^t.bvh:{line}:{col}: expected a number, found '9O'"):
        parse(bad)


# -- frame counts ----------------------------------------------------------------------------

def test_fewer_rows_than_the_header_warns():
    with pytest.warns(mocap.BVHWarning, match="Frames: 3 but 2 complete rows"):
        assert parse(BASE.replace("Frames: 2", "Frames: 3")).n_frames == 2
    with pytest.raises(mocap.BVHParseError, match=r"t.bvh:26:9: the header says Frames: 3"):
        parse(BASE.replace("Frames: 2", "Frames: 3"), strict=True)


def test_partial_last_row_is_dropped_with_a_warning():
    text = BASE.rstrip("\n").rsplit(" ", 5)[0]
    with pytest.warns(mocap.BVHWarning) as record:
        m = parse(text)
    assert m.n_frames == 1
    messages = " ".join(str(w.message) for w in record)
    assert "last frame row is incomplete" in messages and "Frames: 2 but 1" in messages
    with pytest.raises(mocap.BVHParseError, match=r"t.bvh:29:21: the last frame row is incomplete"):
        parse(text, strict=True)


def test_no_rows_where_the_header_promises_some():
    with pytest.raises(mocap.BVHParseError, match=r"t.bvh:26:9: the header says Frames: 2 but 0"):
        parse(BASE[:HEADER_END])
    assert parse(BASE[:HEADER_END].replace("Frames: 2", "Frames: 0")).n_frames == 0


# -- non-finite values ----------------------------------------------------------------------

@pytest.mark.parametrize("token", ["nan", "NaN", "-inf", "Infinity", "1e999"])
def test_non_finite_values_raise_with_their_position(token):
    text = BASE.replace(" 20 90 ", f" 20 {token} ")
    line, col = where(text, token)
    with pytest.raises(mocap.BVHParseError, match=rf"^t.bvh:{line}:{col}: .*allow_nan=True"):
        parse(text)
    m = parse(text, allow_nan=True)
    assert not np.isfinite(m.channels[1, 5])


def test_non_finite_offset_raises():
    text = BASE.replace("OFFSET 0 5 0", "OFFSET 0 nan 0")
    with pytest.raises(mocap.BVHParseError, match=r"^t.bvh:8:12: OFFSET Y of 'Spine' is 'nan', not a finite number"):
        parse(text)


# -- defects ---------------------------------------------------------------------------------

DEFECTS = [
    # (name, mutation, needle locating the error in the mutated text, message fragment)
    ("unknown keyword", ("OFFSET 0 5 0", "OFSET 0 5 0"), "OFSET", "expected OFFSET in 'Spine', found 'OFSET'"),
    ("unknown keyword between joints", ("\tJOINT LeftLeg", "\tJOINTS LeftLeg"), "JOINTS",
     "expected JOINT, End Site or '}' in 'Hips', found 'JOINTS'"),
    ("missing opening brace", ("ROOT Hips\n{\n", "ROOT Hips\n"), "OFFSET", "expected '{' after 'Hips', found 'OFFSET'"),
    ("missing closing brace", ("\t}\n}\nMOTION", "\t}\nMOTION"), "MOTION", "expected JOINT, End Site or '}' in 'Hips', found 'MOTION'"),
    ("non-numeric offset", ("OFFSET 0 5 0", "OFFSET 0 five 0"), "five", "expected OFFSET Y of 'Spine' (a number), found 'five'"),
    ("short offset", ("OFFSET 0 5 0\n", "OFFSET 0 5\n"), "CHANNELS 3 Z", "expected OFFSET Z of 'Spine' (a number), found 'CHANNELS'"),
    ("too many channels", ("CHANNELS 3 Zrotation Yrotation Xrotation", "CHANNELS 7 Zrotation Yrotation Xrotation"), "7",
     "expected a channel count from 0 to 6, found '7'"),
    ("unknown channel", ("3 Zrotation Yrotation Xrotation", "3 Zrotation Wrotation Xrotation"), "Wrotation",
     "expected a channel name (Xposition ... Zrotation), found 'Wrotation'"),
    ("duplicate channel", ("3 Zrotation Yrotation Xrotation", "3 Zrotation Zrotation Xrotation"), "Zrotation Xrot",
     "duplicate channel Zrotation in 'Spine'"),
    ("channels in an End Site", ("OFFSET 0 3 0", "OFFSET 0 3 0\n\t\t\tCHANNELS 0"), "CHANNELS 0", "an End Site cannot have CHANNELS"),
    ("duplicate joint name", ("JOINT LeftLeg", "JOINT Spine"), ("Spine", 1), "duplicate joint name 'Spine' (first at t.bvh:6:8)"),
    ("missing name", ("JOINT LeftLeg", "JOINT"), "\n\t{\n\t\tOFFSET 2", "expected a joint name after JOINT"),
    ("no HIERARCHY", ("HIERARCHY\n", ""), "ROOT", "expected HIERARCHY, found 'ROOT'"),
    ("JOINT at the top", ("ROOT Hips", "JOINT Hips"), "JOINT Hips", "expected ROOT, found 'JOINT'"),
    ("ROOT inside a joint", ("\tJOINT LeftLeg", "\tROOT LeftLeg"), "ROOT LeftLeg", "expected JOINT, End Site or '}' in 'Hips', found 'ROOT'"),
    ("End without Site", ("\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 3 0", "\t\tEnd\n\t\t{\n\t\t\tOFFSET 0 3 0"), "{\n\t\t\tOFFSET 0 3",
     "expected 'Site' after 'End', found '{'"),
    ("text after the hierarchy", ("}\nMOTION", "}\nMOTIONS"), "MOTIONS", "expected ROOT or MOTION after the hierarchy, found 'MOTIONS'"),
    ("no Frames line", ("Frames: 2\n", ""), "Frame Time", "expected 'Frames:', found 'Frame'"),
    ("Frames not an integer", ("Frames: 2", "Frames: 2.5"), "2.5", "expected a whole number of frames after 'Frames:', found '2.5'"),
    ("Frames missing value", ("Frames: 2", "Frames:"), "\nFrame Time", "expected a whole number of frames after 'Frames:', found nothing"),
    ("zero frame time", ("Frame Time: 0.0083333", "Frame Time: 0"), "0\n1 2", "expected a positive frame time in seconds"),
    ("negative frame time", ("Frame Time: 0.0083333", "Frame Time: -0.01"), "-0.01", "expected a positive frame time"),
    ("non-numeric value", ("-10 20 90", "-10 2O 90"), "2O", "expected a number, found '2O'"),
    ("two dots", ("-10 20 90", "-10 2.0.0 90"), "2.0.0", "expected a number, found '2.0.0'"),
    ("short row in the middle", ("5 5 5\n", "5 5\n"), "\n-1 2.5", "expected 12 values on a frame row, found 11"),
    ("long row", ("5 5 5\n", "5 5 5 5\n"), "5\n-1", "expected 12 values on a frame row, found more"),
    ("end of file in the hierarchy", (BASE[BASE.index("\t\t\tOFFSET 0 -4"):], ""), None, "found the end of the file"),
    ("empty file", (BASE, ""), None, "expected HIERARCHY, found the end of the file"),
]


@pytest.mark.parametrize("name,mutation,needle,message", DEFECTS, ids=[d[0] for d in DEFECTS])
def test_defect_raises_with_line_and_column(name, mutation, needle, message):
    old, new = mutation
    assert old in BASE
    text = BASE.replace(old, new, 1)
    with pytest.raises(mocap.BVHParseError) as info:
        parse(text)
    msg = str(info.value)
    assert isinstance(info.value, ValueError)
    if needle is None:
        assert re.match(r"^t\.bvh:\d+:\d+: ", msg), msg
    else:
        line, col = where(text, *needle) if isinstance(needle, tuple) else where(text, needle)
        assert msg.startswith(f"t.bvh:{line}:{col}: "), (msg, line, col)
    assert message in msg, msg


def test_columns_count_characters_not_bytes():
    text = BASE.replace("JOINT LeftLeg", "JOINT Épaule").replace("OFFSET 2 -1 0", "OFFSET 2 x 0")
    with pytest.raises(mocap.BVHParseError, match=r"^t.bvh:17:12: "):
        parse(text)


def test_error_positions_hold_with_crlf_and_cr_breaks():
    text = BASE.replace("OFFSET 0 5 0", "OFFSET 0 five 0")
    for brk in ["\r\n", "\r"]:
        with pytest.raises(mocap.BVHParseError, match=r"^t.bvh:8:12: "):
            parse(text.replace("\n", brk))


def test_load_reports_the_path(tmp_path):
    path = tmp_path / "bad.bvh"
    path.write_text(BASE.replace("Frames: 2", "Frames: x"))
    with pytest.raises(mocap.BVHParseError, match=rf"^{re.escape(str(path))}:26:9: "):
        mocap.load(path)


def test_warnings_are_warnings_not_prints(recwarn):
    parse(BASE)
    assert not [w for w in recwarn if issubclass(w.category, mocap.BVHWarning)]
    with warnings.catch_warnings():
        warnings.simplefilter("error", mocap.BVHWarning)
        with pytest.raises(mocap.BVHWarning):
            parse(BASE.replace("Frames: 2", "Frames: 5"))
