"""Joint-name mappings: every corpus convention detected, clear errors for the rest."""

import pytest

from conftest import CLIPS, DATA, load_quiet
from mocap import parse
from mocap.cli import sample_path
from mocap.humanoid import EFFECTORS, ROLES, humanoid, load_mapping, shipped_mappings

EXPECTED = {"cmu": "cmu", "deepmotionediting": "cmu", "xia-cmuskel": "cmu", "pybvh_test3": "cmu", "cmu-max": "cmu_max",
            "bandai": "bandai", "pymo": "pymo", "assimp": "assimp", "pybvh_test2": "assimp"}


def expected(stem):
    return next(v for k, v in sorted(EXPECTED.items(), key=lambda kv: -len(kv[0])) if stem.startswith(k))


@pytest.mark.parametrize("path", CLIPS, ids=lambda p: p.stem)
def test_every_corpus_skeleton_is_detected(path):
    body = humanoid(load_quiet(path).skeleton)
    assert body.mapping.name == expected(path.stem)
    sk = body.skeleton
    chains = body.chains()
    assert set(chains) == {"trunk", "head", "left_arm", "right_arm", "left_leg", "right_leg"}
    for name, chain in chains.items():  # each chain runs down the hierarchy from its sub-base
        assert all(sk.parents[b] >= 0 for b in chain[1:])
    assert chains["left_arm"][0] == chains["right_arm"][0] == chains["head"][0] == body.joint("chest")
    assert chains["left_leg"][0] == chains["trunk"][0] == body.joint("pelvis")
    for part in EFFECTORS:
        assert body.effector(part) == chains[{"head": "head"}.get(part, part.replace("hand", "arm").replace("foot", "leg"))][-1]


def test_shipped_mappings_name_known_roles():
    maps = shipped_mappings()
    assert {"cmu", "cmu_max", "bandai", "pymo", "assimp", "mixamo"} <= set(maps)
    for m in maps.values():
        assert set(m.joints) <= set(ROLES)


def _renamed(text, **names):
    for old, new in names.items():
        text = text.replace(f"JOINT {old}\n", f"JOINT {new}\n")
    return parse(text.encode())


def test_mixamo_names_are_detected():
    text = sample_path().read_text()
    names = ["Hips", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "RightUpLeg", "RightLeg", "RightFoot", "RightToeBase",
             "LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand", "RightShoulder", "RightArm", "RightForeArm", "RightHand", "Head"]
    text = text.replace("ROOT Hips", "ROOT mixamorig:Hips")
    motion = _renamed(text, **{n: f"mixamorig:{n}" for n in names})
    body = humanoid(motion.skeleton)
    assert body.mapping.name == "mixamo" and motion.skeleton.names[body.effector("left_hand")] == "mixamorig:LeftHand"


def test_unknown_skeleton_says_what_is_missing_and_how_to_map_it():
    motion = _renamed((DATA / "pymo_av-8walk-meredith-hvha-rep1.bvh").read_text().replace("\r", ""), LeftLeg="LeftShin")
    with pytest.raises(ValueError) as e:
        humanoid(motion.skeleton)
    msg = str(e.value)
    assert "LeftShin" in msg and "left_knee ('LeftLeg')" in msg and "[joints]" in msg and "--map" in msg


def test_a_mapping_file_maps_a_renamed_skeleton(tmp_path):
    motion = _renamed((DATA / "pymo_av-8walk-meredith-hvha-rep1.bvh").read_text().replace("\r", ""), LeftLeg="LeftShin")
    text = open(shipped_mappings()["pymo"].source).read()
    path = tmp_path / "mine.toml"
    path.write_text(text.replace('name = "pymo"', 'name = "mine"').replace('"LeftLeg"', '"LeftShin"'))
    body = humanoid(motion.skeleton, path)
    assert body.mapping.name == "mine" and motion.skeleton.names[body.joint("left_knee")] == "LeftShin"
    with pytest.raises(ValueError, match="mapping 'cmu_max' does not fit this skeleton: it lacks"):
        humanoid(motion.skeleton, "cmu_max")


@pytest.mark.parametrize("text,match", [
    ("[joints]\nknee = 'LeftLeg'\n", "unknown role 'knee'"),
    ("[joints]\nhead = 3\n", "role 'head' must name a joint"),
    ("name = 'x'\n", r"expected a \[joints\] table"),
    ("[joints\n", "m.toml: "),
])
def test_bad_mapping_files_are_named(tmp_path, text, match):
    path = tmp_path / "m.toml"
    path.write_text(text)
    with pytest.raises(ValueError, match=match):
        load_mapping(path)


def test_a_skeletons_body_is_kept_with_it_but_not_pickled():
    import pickle

    skeleton = load_quiet(sample_path()).skeleton
    body = humanoid(skeleton)
    assert humanoid(skeleton) is body  # (kept: its lookups worked out once per skeleton)
    copy = pickle.loads(pickle.dumps(skeleton))
    assert "_humanoid" not in copy.__dict__ and "_humanoid" not in pickle.dumps(skeleton).decode("latin-1")
    assert humanoid(copy).joints == body.joints and humanoid(copy).mapping.name == body.mapping.name
