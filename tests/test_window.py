"""The interactive viewer: its state machine, and the window itself run headless (EGL)."""

import numpy as np
import pytest

from conftest import needs_gl
from viewer.window import ViewerState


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
    from viewer.window import run

    played = run(walk, walk, triangles=5480, size=(320, 240), backend="headless", max_frames=4)
    assert played.frame > 0 and played.playing
