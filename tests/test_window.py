"""The interactive viewer: its state machine, and the window itself run headless (EGL)."""

import numpy as np
import pytest

from conftest import needs_gl
from mocap.viewer.window import ViewerState


def state():
    return ViewerState(n_frames=100, fps=120.0, target=np.zeros(3), distance=10.0)


def test_playback_keys_and_clock():
    s = state()
    s.tick(0.5)  # 60 frames at 120 fps
    assert s.frame == 60 and s.playing
    s.key("SPACE")
    s.tick(1.0)
    assert s.frame == 60 and not s.playing
    s.key("RIGHT"), s.key("RIGHT"), s.key("LEFT")
    assert s.frame == 61
    s.key("HOME")
    assert s.frame == 0
    s.key("END")
    assert s.frame == 99
    s.key("UP"), s.key("UP")
    assert s.speed == 4.0
    s.key("SPACE")
    s.tick(0.1)  # 0.1 s x 120 fps x 4 = 48 frames, looping past the end
    assert s.frame == (99 + 48) % 100
    s.key("O")
    assert s.overlay
    assert s.mesh and not s.bones
    s.key("M"), s.key("K")
    assert not s.mesh and s.bones


def test_camera_orbits_pans_zooms_scrubs_and_resets():
    s = state()
    eye = s.camera().eye.copy()
    s.drag(50, 0)
    assert not np.allclose(s.camera().eye, eye) and np.linalg.norm(s.camera().eye - s.target) == pytest.approx(10.0)
    s.drag(10, 10, pan=True)
    assert not np.allclose(s.target, 0.0)
    s.zoom(2)
    assert s.distance == pytest.approx(10.0 * 0.81)
    s.scrub(320, 640)
    assert s.frame == 49
    s.drag(0, 1000)
    assert s.pitch <= 1.4
    s.key("R")
    np.testing.assert_allclose(s.camera().eye, eye)


@needs_gl
def test_the_window_plays_headless(walk):
    pytest.importorskip("moderngl_window")
    from mocap.viewer.window import run

    played = run(walk, walk, triangles=5480, size=(320, 240), backend="headless", max_frames=4)
    assert played.frame > 0 and played.playing


def _xvfb(display):
    """A virtual X screen on ``display`` (Debian's xvfb), or None where it is missing."""
    import shutil
    import subprocess

    if shutil.which("Xvfb") is None:
        return None
    return subprocess.Popen(["Xvfb", display, "-screen", "0", "1280x800x24", "-nolisten", "tcp"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def test_mocap_view_opens_a_real_window_from_the_command_line(tmp_path):
    """`mocap view` under Xvfb: the command itself, its window's screenshot shows the body on the
    floor (body-coloured pixels), and nothing but our own lines on stderr."""
    import os
    import subprocess
    import sys
    import time

    from mocap.cli import sample_path

    display = f":{90 + os.getpid() % 500}"
    server = _xvfb(display)
    if server is None:
        pytest.skip("no Xvfb here (Debian: apt install xvfb)")
    try:
        from PIL import ImageGrab

        time.sleep(1.0)
        env = {**os.environ, "DISPLAY": display}
        view = subprocess.Popen([sys.executable, "-m", "mocap.cli", "view", str(sample_path())], env=env,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        shot = None
        for _ in range(60):  # until the window has drawn the body, at most a minute
            time.sleep(1.0)
            assert view.poll() is None, view.communicate()
            shot = np.asarray(ImageGrab.grab(xdisplay=display).convert("RGB")).astype(int)
            body = (shot[..., 0] > shot[..., 2] + 40) & (shot[..., 0] > 120)  # the body's warm skin against grey and blue
            if body.sum() > 500:
                break
        view.terminate()
        _, err = view.communicate(timeout=30)
        assert body.sum() > 500, "no body in the window"
        rows = np.flatnonzero(body.any(1))
        assert rows.max() - rows.min() > 60  # a standing figure, not a speck
        assert "moderngl_window" not in err and "Traceback" not in err, err
    finally:
        server.terminate()
        server.wait()


def test_mocap_view_without_a_display_says_so_in_one_line():
    import os
    import subprocess
    import sys

    from mocap.cli import sample_path

    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    done = subprocess.run([sys.executable, "-m", "mocap.cli", "view", str(sample_path())], env=env, capture_output=True, text=True)
    assert done.returncode == 1
    assert done.stderr == ("mocap: error: mocap view needs a display (DISPLAY is not set); without one, `mocap render "
                           "IN.bvh -o frames/ --frames 0:100` draws the clip headless\n")
