"""Issue 18's newcomer papercuts: the base install runs every command, the NaN refusal names
the command line's flag, raw joint names as effectors without a humanoid mapping."""

import importlib.util
import json
import re
import subprocess
import sys
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import mocap
from mocap import ops
from mocap.cli import main, sample_path
from mocap.edit import Reach
from mocap.humanoid import humanoid, name_prefix
from mocap.edit.joint_reach import reach_joints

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
    """Every package the commands check for is a base dependency (pip install -e . with no extras)."""
    base = {d.split(">")[0].split("=")[0].split("[")[0].strip().lower()
            for d in tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]}
    assert set(ops.drawing.PACKAGES.values()) <= base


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


TAIL = ("HIERARCHY\nROOT Base\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
        + "".join(f"{' ' * k}JOINT {name}\n{' ' * k}{{\n{' ' * k} OFFSET 0 1 0\n{' ' * k} CHANNELS 3 Zrotation Xrotation Yrotation\n"
                  for k, name in enumerate(["Seg1", "Seg2", "Tip"], 1))
        + "    End Site\n    {\n     OFFSET 0 1 0\n    }\n" + "".join(f"{' ' * k}}}\n" for k in (3, 2, 1)) + "}\n"
        + "MOTION\nFrames: 40\nFrame Time: 0.033333\n" + "0 0 0 0 0 0 0 0 0 0 0 0 0 0 0\n" * 40)


def test_a_prefixed_rig_is_mapped_and_its_joint_names_reach(capsys, tmp_path):
    """A rig_-prefixed CMU walk: detected as cmu (names tried with the prefix), raw joint effector edited."""
    text = sample_path().read_text()
    rig = tmp_path / "rig.bvh"
    rig.write_text(re.sub(r"^(\s*(?:ROOT|JOINT)\s+)(\S+)", r"\1rig_\2", text, flags=re.M))
    motion = mocap.load(rig)
    assert name_prefix(motion.skeleton) == "rig_"
    body = humanoid(motion.skeleton)
    assert body.mapping.name == "cmu" and motion.skeleton.names[body.joint("left_wrist")] == "rig_LeftHand"
    status, out, err = run(capsys, "edit", rig, "--reach", "rig_LeftHand@200:260=5,16,4", "-o", tmp_path / "out.bvh")
    assert status == 0 and err == "" and "mapping cmu" in out and "reach left_wrist (rig_LeftHand) [200, 260)" in out
    edited = mocap.load(tmp_path / "out.bvh")
    np.testing.assert_array_equal(edited.channels[:200], motion.channels[:200])
    assert not np.array_equal(edited.channels[200:260], motion.channels[200:260])


def test_raw_joint_names_reach_on_a_skeleton_no_mapping_fits(capsys, tmp_path):
    tail = tmp_path / "tail.bvh"
    tail.write_text(TAIL)
    status, out, err = run(capsys, "edit", tail, "--reach", "Tip@10:30=1,2,0", "-o", tmp_path / "out.bvh",
                           "--report", tmp_path / "r.json")
    assert status == 0 and err == "" and "no humanoid mapping" in out and "reach Tip [10, 30) from Seg1: 100%" in out
    report = json.loads((tmp_path / "r.json").read_text())
    assert report["mapping"] is None and report["tasks"][0]["reached"] == 1.0 and report["unmet"] == []
    source, edited = mocap.load(tail), mocap.load(tmp_path / "out.bvh")
    tip = edited.fk(joints=["Tip"]).positions[:, -1]
    np.testing.assert_allclose(tip[16:24], np.tile([1.0, 2.0, 0.0], (8, 1)), atol=1e-4)  # held between the eases (6 frames)
    np.testing.assert_array_equal(edited.channels[:10], source.channels[:10])
    np.testing.assert_array_equal(edited.channels[30:], source.channels[30:])
    status, _, err = run(capsys, "edit", tail, "--reach", "left_hand@10:30=1,2,0", "-o", tmp_path / "no.bvh")
    assert status == 1 and "no shipped joint-name mapping fits" in err
    with pytest.raises(ValueError, match="waypoints need a humanoid"):
        reach_joints(source, [Reach("Tip", (1, 2, 0), 10, 30, via=((1, 1, 1),))])
    in_python, python_report = mocap.edit.edit(source, [Reach("Tip", (1, 2, 0), 10, 30)])  # the library as the command
    mocap.save(in_python, tmp_path / "python.bvh")
    assert (tmp_path / "python.bvh").read_bytes() == (tmp_path / "out.bvh").read_bytes() and python_report["mapping"] is None


def test_dev_demo_resolves_paths_where_it_is_run(tmp_path, monkeypatch):
    """``python3 some/clone/dev.py demo walk.bvh --out dd`` reads and writes relative to the user's
    folder, not the checkout's; tests still run in the checkout."""
    import subprocess

    spec = importlib.util.spec_from_file_location("dev_script", Path(__file__).resolve().parents[1] / "dev.py")
    dev = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(dev)
    runs = []
    monkeypatch.setattr(dev, "ensure_env", lambda extras: None)
    monkeypatch.setattr(subprocess, "run", lambda cmd, cwd=None, **k: runs.append((cmd, cwd)) or subprocess.CompletedProcess(cmd, 0))
    monkeypatch.chdir(tmp_path)
    for task in (["demo", "walk.bvh", "--out", "dd"], ["test", "-x"]):
        with pytest.raises(SystemExit):
            dev.main(task)
    (demo, demo_cwd), (_, test_cwd) = runs
    assert demo[-3:] == ["walk.bvh", "--out", "dd"] and demo_cwd is None  # the user's folder
    assert test_cwd == dev.ROOT
    assert not (dev.ROOT / "dd").exists()


def test_demo_of_a_missing_file_says_so_and_creates_nothing(tmp_path, capsys):
    out = tmp_path / "dd"
    assert main(["demo", str(tmp_path / "nope.bvh"), "--out", str(out)]) == 1
    assert capsys.readouterr().err.strip().endswith(f"{tmp_path / 'nope.bvh'}: no such file or directory")
    assert not out.exists()


def test_installed_packages_live_under_mocap():
    """kernels/ and viewer/ install as mocap.kernels and mocap.viewer (a `kernels` distribution is
    on PyPI): pyproject lists only mocap's packages, and no source imports the folders by bare
    top-level names. (.ci/wheel-beside-kernels installs the built wheel beside PyPI's kernels.)"""
    root = Path(__file__).resolve().parents[1]
    config = tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert all(p == "mocap" or p.startswith("mocap.") for p in config["packages"])
    assert config["package-dir"] == {"mocap.kernels": "kernels", "mocap.viewer": "viewer"}
    bare = re.compile(r"\bfrom (kernels|viewer)\b|(?<!from mocap )\bimport ([\w.]+\s*,\s*)*(kernels|viewer)\b")  # (in strings too)
    sources = [p for d in ("mocap", "kernels", "viewer", "tests", "bench") for p in (root / d).rglob("*.py")]
    assert [str(p.relative_to(root)) for p in sources if bare.search(p.read_text())] == []
    from mocap import kernels, viewer

    assert kernels.__name__ == "mocap.kernels" and viewer.__name__ == "mocap.viewer"


def test_info_says_the_height_and_the_units_it_suggests(capsys):
    """``mocap info`` gives the body's height in the file's units and the unit a person's size
    suggests (CMU's scaled units are none of the usual ones; the same walk in centimetres is)."""
    walk = mocap.load(sample_path())
    s = ops.summary([walk])
    assert s["units"] is None and 20 < s["height"] < 35
    sk = walk.skeleton  # the walk in centimetres: one CMU unit is 5.64 cm
    moves = np.isin(np.arange(sk.n_channels), sk.pos_cols[sk.pos_cols >= 0])
    scaled = mocap.Motion(replace(sk, offsets=sk.offsets * 5.64), np.where(moves, walk.channels * 5.64, walk.channels), walk.frame_time)
    s = ops.summary([scaled])
    assert s["units"] == "centimetres" and 120 < s["height"] < 220
    assert main(["info", str(sample_path())]) == 0
    assert re.search(r"height: about 2\d\.\d+ units \(in no usual unit: 1 unit is about [5-7]\.\d+ cm", capsys.readouterr().out)

def test_the_command_line_imports_no_kernels_until_a_command_needs_them():
    """``mocap --help`` is quick: importing ``mocap.cli`` (and ``mocap``) pulls in neither
    numba, scipy nor numpy; the public names still come on first use."""
    code = ("import sys, mocap, mocap.cli; heavy = [m for m in ('numba', 'scipy', 'numpy') if m in sys.modules]; "
            "assert not heavy, heavy; assert mocap.load.__module__ == 'mocap.bvh_stream' and mocap.TOLERANCE > 0")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert sorted(dir(mocap)) == sorted(set(dir(mocap))) and set(mocap.__all__) <= set(dir(mocap))


def test_a_first_run_says_which_kernel_compiles_every_few_seconds():
    """The first run printed one line, then nothing for 112 s while the kernels compiled."""
    import io
    import time

    from numba.core import event

    from mocap.first_run import compile_progress
    from mocap.kernels import look

    said = io.StringIO()
    with compile_progress(said, every=0.02):
        data = {"dispatcher": look.follow_yaw, "args": (), "return_type": None}
        event.start_event("numba:compile", data=data)
        time.sleep(0.2)
        event.end_event("numba:compile", data=data)
        time.sleep(0.05)
        ended = said.getvalue()
        time.sleep(0.1)
    assert said.getvalue() == ended  # nothing compiles: nothing said
    lines = ended.splitlines()
    assert lines and all(re.fullmatch(r"mocap: compiling the kernels: [01] of \d{2,}, now kernels\.look\.follow_yaw "
                                      r"\(0 min 00 s so far; .+ in all\)", line) for line in lines)
