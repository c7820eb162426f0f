"""Frames per second of the renderer at 640x480 over the original work's triangle series, with
the character animated from mocap alone and from mocap plus a live FABRIK edit (the left hand
held on a point, solved for each frame as it is drawn), side by side; kinematics and drawing
timed apart. The original work: 23.8 down to 7 fps (mocap) and 32 down to 10.2 (mocap plus
FABRIK) from 5480 to 12000 triangles, on a laptop GPU."""

import time

import numpy as np
import pytest

import mocap
from mocap.cli import sample_path
from mocap.humanoid import humanoid
from mocap.live import LiveChain

SERIES = [5480, 5546, 5604, 5658, 10100, 12000]
ORIGINAL = {"mocap": [23.8, 19.6, 16.4, 12.8, 9.8, 7.0], "fabrik": [32.0, 25.4, 20.6, 16.0, 11.8, 10.2]}  # Table 5.2, mean of 5 runs
FRAMES = range(200, 320)


def _moderngl():
    try:
        import moderngl

        moderngl.create_standalone_context(backend="egl").release()
    except Exception as e:
        pytest.skip(f"no headless OpenGL context: {e}")


@pytest.mark.parametrize("mode", ["mocap", "fabrik"])
@pytest.mark.parametrize("triangles", SERIES)
def test_render_fps(benchmark, threads, triangles, mode):
    """One numba thread: a frame's kinematics is too small to share, and the renderer's own
    threads (llvmpipe) would only make waking numba's slower."""
    _moderngl()
    threads(1)
    from mocap.viewer.clip import render_clip

    walk = mocap.load(sample_path())
    body = humanoid(walk.skeleton)
    shoulder, wrist = body.joint("left_shoulder"), body.joint("left_wrist")
    start = walk.fk(slice(250, 251)).positions[0]
    target = start[shoulder] + 0.8 * (start[wrist] - start[shoulder]) + [0.0, 1.5, 1.5]
    _, _, (camera, *_), renderer = render_clip(walk, np.arange(200, 320), (640, 480), triangles)
    clock = {"kinematics": 0.0, "render": 0.0}
    live = LiveChain(walk, wrist, shoulder)

    def play():
        for f in FRAMES:
            t0 = time.perf_counter()
            if mode == "fabrik":  # the live edit: this frame's arm solved for the point as it is drawn
                positions, rotations = live.pose(f, target)
            else:
                pose = walk.fk(np.array([f]))
                positions, rotations = pose.positions[0], pose.rotations[0]
            t1 = time.perf_counter()
            renderer.render(camera, positions, rotations)
            clock["kinematics"] += t1 - t0
            clock["render"] += time.perf_counter() - t1

    play()
    clock.update(kinematics=0.0, render=0.0)
    benchmark.pedantic(play, rounds=5, iterations=1)
    n = 5 * len(FRAMES)
    fps = len(FRAMES) / benchmark.stats["mean"]
    benchmark.extra_info.update(triangles=triangles, mode=mode, fps=fps, kinematics_ms=clock["kinematics"] / n * 1e3,
                                render_ms=clock["render"] / n * 1e3,
                                kinematics_share=clock["kinematics"] / (clock["kinematics"] + clock["render"]))
    assert renderer.triangles == pytest.approx(triangles, rel=0.01)
    if mode == "fabrik":
        positions, _ = live.pose(250, target)  # the frame the point was taken from: within reach
        assert np.linalg.norm(positions[wrist] - target) < 1e-3  # the arm did reach the point


@pytest.mark.parametrize("n_characters", [1, 10, 100])
def test_render_crowd(benchmark, threads, n_characters):
    """A crowd of walkers (5480 triangles each) on a grid, each at its own frame of the walk, all
    in one instanced draw call (every character's joint matrices in one texture, a row each); FK
    of every character each frame, timed apart from the drawing."""
    _moderngl()
    threads(1)
    from mocap.viewer.clip import render_clip
    from mocap.viewer.render import Camera

    walk = mocap.load(sample_path())
    side = int(np.ceil(np.sqrt(n_characters)))
    spacing = 30.0  # about a body height apart
    shifts = np.array([[(k % side) * spacing, 0.0, (k // side) * spacing] for k in range(n_characters)])
    shifts -= shifts.mean(0)
    frames = np.arange(200, 320)
    _, _, (camera,), renderer = render_clip(walk, frames[:1], (640, 480), 5480)
    reach = spacing * side
    camera = Camera(camera.target + np.array([0.0, 0.6, 1.0]) * (reach + 60.0), camera.target, 45.0)
    renderer.depth = reach + 100.0
    clock = {"kinematics": 0.0, "render": 0.0}

    def play():
        for f in frames:
            t0 = time.perf_counter()
            pose = walk.fk((f + 7 * np.arange(n_characters)) % walk.n_frames)
            bodies = [(pose.positions[k] + shifts[k], pose.rotations[k]) for k in range(n_characters)]
            t1 = time.perf_counter()
            renderer.fbo.use()
            renderer.draw(camera, bodies)
            renderer.ctx.finish()
            clock["kinematics"] += t1 - t0
            clock["render"] += time.perf_counter() - t1

    play()
    clock.update(kinematics=0.0, render=0.0)
    benchmark.pedantic(play, rounds=3, iterations=1)
    image = np.frombuffer(renderer.fbo.read(components=3), np.uint8).reshape(480, 640, 3)
    skin = (image[..., 0].astype(int) - image[..., 2] > 30).sum()
    assert skin > 200 * min(n_characters, 25)  # the walkers are in the picture
    n = 3 * len(frames)
    benchmark.extra_info.update(characters=n_characters, triangles=n_characters * renderer.triangles,
                                fps=len(frames) / benchmark.stats["mean"], kinematics_ms=clock["kinematics"] / n * 1e3,
                                render_ms=clock["render"] / n * 1e3)
