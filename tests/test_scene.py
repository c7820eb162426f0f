"""Scene files: made and changed from the command line, validated, unchanged on error."""

import json

import numpy as np
import pytest

from conftest import needs_gl
from mocap.cli import main, sample_path
from mocap.scene import Box, Marker, load_scene, parse_scene, save_scene

EDITS = sample_path().parent / "edits" / "left_hand_touch.toml"


def run(*argv):
    return main([str(a) for a in argv])


@pytest.mark.parametrize("suffix", [".toml", ".json"])
def test_scene_commands_build_a_room(tmp_path, suffix, capsys):
    room = tmp_path / f"room{suffix}"
    assert run("scene", "new", room, "--clip", sample_path(), "--edits", EDITS) == 0
    assert run("scene", "add", room, "box", "table", "--min=-15,0,20", "--max=-4.8,5.6,31") == 0
    assert run("scene", "add", room, "marker", "cup", "--at=8.5,17,19.5") == 0
    assert run("scene", "add", room, "sphere", "ball", "--center=0,1,40", "--radius", "1") == 0
    assert run("scene", "move", room, "table", "--by=1,0,0") == 0
    assert run("scene", "rotate", room, "table") == 0
    assert run("scene", "set", room, "cup", "color=0.1,0.2,0.9") == 0
    assert run("scene", "remove", room, "ball") == 0
    assert run("scene", "set", room, "floor", "height=0.5", "slope=0.1,0") == 0
    assert run("scene", "set", room, "light", "direction=0,1,0") == 0
    assert run("scene", "set", room, "camera", "eye=0,20,80", "target=0,10,0") == 0
    scene = load_scene(room)
    assert (scene.floor, scene.slope, scene.light) == (0.5, (0.1, 0.0), (0.0, 1.0, 0.0))
    assert scene.camera == {"eye": (0.0, 20.0, 80.0), "target": (0.0, 10.0, 0.0), "fov_deg": 45.0}
    table, cup = scene.get("table"), scene.get("cup")
    np.testing.assert_allclose(table.lo, [-14.4, 0.0, 20.4])  # moved, then a quarter turn about its centre
    np.testing.assert_allclose(table.hi, [-3.4, 5.6, 30.6])
    assert cup.color == (0.1, 0.2, 0.9) and [o.name for o in scene.objects] == ["table", "cup"]
    capsys.readouterr()
    assert run("scene", "show", room, "--json") == 0
    shown = json.loads(capsys.readouterr().out)
    assert [b["name"] for b in shown["box"]] == ["table"] and shown["clip"] == str(sample_path())


def test_bad_changes_leave_the_file_as_it_was(tmp_path):
    room = tmp_path / "room.toml"
    assert run("scene", "new", room) == 0
    assert run("scene", "add", room, "box", "table", "--min=0,0,0", "--max=1,1,1") == 0
    before = room.read_bytes()
    assert run("scene", "add", room, "box", "bad", "--min=1,1,1", "--max=0,2,2") == 1  # min above max
    assert run("scene", "add", room, "box", "table", "--min=0,0,0", "--max=2,2,2") == 1  # the name is taken
    assert run("scene", "set", room, "table", "color=red") == 1
    assert run("scene", "set", room, "floor", "tilt=3") == 1  # not a floor key
    assert run("scene", "set", room, "camera", "eye=0,1,2") == 1  # no target
    assert run("scene", "move", room, "nothing", "--by=1,0,0") == 1
    assert run("scene", "new", room) == 1  # exists
    assert room.read_bytes() == before


def test_scene_files_are_validated_and_round_trip(tmp_path):
    with pytest.raises(ValueError, match="box 1: unknown keys \\['colour'\\]"):
        parse_scene({"box": [{"name": "a", "min": [0, 0, 0], "max": [1, 1, 1], "colour": [1, 0, 0]}]})
    with pytest.raises(ValueError, match="\\[light\\]: expected a table of direction"):
        parse_scene({"light": {"colour": [1, 1, 1]}})
    with pytest.raises(ValueError, match="must be unique"):
        parse_scene({"marker": [{"name": "a", "at": [0, 0, 0]}, {"name": "a", "at": [1, 1, 1]}]})
    with pytest.raises(ValueError, match="'radius': expected a positive number"):
        parse_scene({"sphere": [{"name": "s", "center": [0, 0, 0], "radius": -1}]})
    scene = parse_scene({"floor": {"height": 2.0}, "camera": {"eye": [0, 10, 50], "target": [0, 10, 0]},
                         "box": [{"name": "t", "min": [0, 0, 0], "max": [1, 1, 1]}], "marker": [{"name": "m", "at": [1, 2, 3]}]})
    for name in ("s.toml", "s.json"):
        save_scene(scene, tmp_path / name)
        again = load_scene(tmp_path / name)
        assert again.objects == scene.objects and again.camera == scene.camera and again.floor == 2.0
    assert isinstance(scene.get("t"), Box) and isinstance(scene.get("m"), Marker)


def test_scripts_may_aim_at_the_scene_objects(tmp_path):
    from mocap.edit import script as edit_script

    scene = parse_scene({"marker": [{"name": "cup", "at": [8.5, 17.0, 19.5]}],
                         "sphere": [{"name": "ball", "center": [0, 1, 2], "radius": 0.5}]})
    path = tmp_path / "s.toml"
    path.write_text("[[task]]\ntype = 'reach'\neffector = 'left_hand'\ntarget = 'cup'\nframes = [300, 350]\n"
                    "[[task]]\ntype = 'look_at'\ntarget = 'ball:center'\nframes = [300, 350]\n")
    (reach, look), _ = edit_script.load(path, 524, scene)
    np.testing.assert_allclose(reach.target, [8.5, 17.0, 19.5])
    np.testing.assert_allclose(look.target, [0, 1, 2])


def test_a_scenes_floor_is_the_floor_its_edit_plants_feet_on(tmp_path):
    """The edit stands the walker on the floor the picture draws: the scene's height and slope."""
    import mocap
    from mocap.edit import edit, script as edit_script
    from mocap.humanoid import humanoid

    path = tmp_path / "s.toml"
    path.write_text("[[task]]\ntype = 'plant_feet'\n")
    scene = parse_scene({"floor": {"height": 2.0, "slope": [0.0, 0.05]}})
    (plant,), _ = edit_script.load(path, 524, scene)
    assert plant.floor == 2.0 and tuple(plant.slope) == (0.0, 0.05)
    (own,), _ = edit_script.load(path, 524)
    assert own.floor is None and tuple(own.slope) == (0.0, 0.0)
    walk = mocap.load(sample_path())
    edited, report = edit(walk, [plant])
    feet = [humanoid(walk.skeleton).effector(f) for f in ("left_foot", "right_foot")]
    low = edited.fk().positions[:, feet]
    ground = 2.0 + 0.05 * low[..., 2]
    assert report["floor"]["new"] == 2.0 and abs(np.percentile((low[..., 1] - ground).min(1), 2) - 0.0) < 0.6


@needs_gl
def test_a_scene_renders_its_clip_edit_and_objects(tmp_path):
    from PIL import Image

    room = tmp_path / "room.toml"
    run("scene", "new", room, "--clip", sample_path(), "--edits", EDITS)
    run("scene", "add", room, "box", "shelf", "--min=7.5,15.5,18", "--max=10,16.6,21")
    assert run("render", room, "--frames", "300:350:10", "-o", tmp_path / "room.png", "--size", "160x120") == 0
    assert Image.open(tmp_path / "room.png").size == (480, 240)
