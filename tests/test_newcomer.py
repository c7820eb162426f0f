"""Issue 18's newcomer papercuts: the base install runs every command, the NaN refusal names
the command line's flag, raw joint names as effectors without a humanoid mapping."""

import importlib.util
import tomllib
from pathlib import Path

import numpy as np
import pytest

import mocap
from mocap import cli
from mocap.cli import main, sample_path

ROOT = Path(__file__).resolve().parent.parent
NAN_CLIP = b"""HIERARCHY
ROOT Hips
{
 OFFSET 0 0 0
 CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
 JOINT A
 {
  OFFSET 0 1 0
  CHANNELS 3 Zrotation Xrotation Yrotation
  End Site
  {
   OFFSET 0 1 0
  }
 }
}
MOTION
Frames: 2
Frame Time: 0.033333
0 0 0 0 0 0 0 0 0
0 nan 0 0 0 0 0 0 0
"""


def run(capsys, *argv):
    status = main(list(map(str, argv)))
    out, err = capsys.readouterr()
    return status, out, err


def test_the_nan_refusal_names_the_flag_and_the_flag_keeps_them(capsys, tmp_path):
    clip = tmp_path / "nan.bvh"
    clip.write_bytes(NAN_CLIP)
    status, _, err = run(capsys, "info", clip)
    assert status == 1 and "--allow-nan" in err and "allow_nan=True" in err
    assert run(capsys, "info", clip, "--allow-nan")[0] == 0
    assert run(capsys, "fk", clip, "-o", tmp_path / "p.npz", "--allow-nan")[0] == 0
    assert run(capsys, "convert", clip, tmp_path / "copy.bvh", "--allow-nan")[0] == 0
    assert np.isnan(mocap.load(tmp_path / "copy.bvh", allow_nan=True).channels[1, 1])
    with pytest.raises(ValueError, match="mocap convert --allow-nan"):
        mocap.save(mocap.load(clip, allow_nan=True), tmp_path / "again.bvh")


def test_the_base_install_brings_what_render_view_and_export_import():
    """Every package the CLI checks for is a base dependency (pip install -e . with no extras)."""
    base = {d.split(">")[0].split("=")[0].split("[")[0].strip().lower()
            for d in tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]}
    assert set(cli.PACKAGES.values()) <= base


@pytest.mark.parametrize("command,module,package", [
    ("render", "moderngl", "moderngl"), ("render", "PIL", "pillow"), ("view", "moderngl_window", "moderngl-window"),
    ("export", "pygltflib", "pygltflib")])
def test_a_missing_package_is_one_line_naming_the_install_before_any_work(capsys, tmp_path, monkeypatch, command, module,
                                                                         package):
    find = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == module else find(name, *a))
    out = tmp_path / ("walk.glb" if command == "export" else "walk.png")
    argv = [command, sample_path()] + ([] if command == "view" else ["-o", out])
    status, printed, err = run(capsys, *argv)
    assert status == 1 and printed == ""
    assert f"pip install {package} " in err and "pip install -e ." in err and len(err.strip().splitlines()) == 1
    assert not out.exists()
