"""Shared fixtures: the real clips every corpus-wide test runs over."""

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

import mocap
from mocap.cli import main, sample_path

HERE = Path(__file__).parent
DATA = HERE / "data"
SHARED = HERE.parent.parent / "shared" / "data" / "bvh"

CLIPS = sorted({p.name: p for p in [sample_path(), *DATA.glob("*.bvh"), *SHARED.glob("*.bvh")]}.values())


@pytest.fixture(scope="session", autouse=True)
def compiled_kernels():
    """The kernels compiled (or loaded) before any test: a command's first-compile notice on
    stderr then never lands in a test that checks stderr is empty."""
    from mocap import kernels

    kernels.warmup()


def _gl_missing():
    """Why no headless OpenGL context can be made here, or None."""
    try:
        import moderngl

        moderngl.create_standalone_context(backend="egl").release()
        return None
    except Exception as e:  # no moderngl, no Mesa, no EGL
        return f"no headless OpenGL context: {e}"


GL_MISSING = _gl_missing()
needs_gl = pytest.mark.skipif(GL_MISSING is not None, reason=str(GL_MISSING))


def _numpy_is_libm():
    """Whether numpy's transcendental functions give libm's bits here (the kernels' ``math``
    calls): numpy built with AVX-512 paths (a Zen 4 or 5, a recent Xeon) takes its own SIMD
    ``sin``, ``arctan2``... there, 1 ulp off on a share of inputs."""
    x = np.linspace(-3.0, 3.0, 2001)
    return all(np.array_equal(f(*args), [g(*v) for v in zip(*args)]) for f, g, args in (
        (np.sin, math.sin, (x,)), (np.cos, math.cos, (x,)), (np.arccos, math.acos, (x / 3.0,)),
        (np.arctan2, math.atan2, (x, x[::-1] + 0.1)), (np.exp, math.exp, (x,))))


NUMPY_IS_LIBM = _numpy_is_libm()


def assert_numpys(got, want):
    """``got`` (a kernel's) is numpy's ``want`` bit for bit where numpy's transcendental functions
    are libm's (``NUMPY_IS_LIBM``), else within what their last bits carry through (1e-12)."""
    got, want = np.asarray(got), np.asarray(want)
    if NUMPY_IS_LIBM:
        np.testing.assert_array_equal(got, want)
        assert got.astype(np.float64).tobytes() == want.astype(np.float64).tobytes()  # (signed zeros too)
    else:
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * max(float(np.abs(want).max(initial=0.0)), 1.0))


def cli(capsys, *argv):
    """``(status, stderr)`` of ``mocap argv`` run in this process (argparse's refusals as their status)."""
    try:
        status = main([str(a) for a in argv])
    except SystemExit as e:
        status = e.code
    return status, capsys.readouterr().err


def walk_batch(tmp_path, copies, jobs):
    """``(out, argv)``: ``copies`` of the bundled walk in ``tmp_path/in`` and the command line
    that plants their feet in a batch of ``jobs`` workers into ``out`` (``tmp_path/out``)."""
    import shutil
    import sys

    root = tmp_path / "in"
    root.mkdir()
    for i in range(copies):
        shutil.copy(sample_path(), root / f"walk{i:02d}.bvh")
    out = tmp_path / "out"
    return out, [sys.executable, "-m", "mocap.cli", "batch", "edit", str(root), "-o", str(out), "--plant-feet", "--jobs", str(jobs)]

def load_quiet(path, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mocap.BVHWarning)
        return mocap.load(path, **kw)


def mixamo_walk():
    """The bundled walk under Mixamo's names (mixamorig:...), the joints beyond Mixamo's roles
    (its spine and neck, named otherwise in Mixamo) renamed ``rig_...``."""
    text = sample_path().read_text()
    for name in ["Hips", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "RightUpLeg", "RightLeg", "RightFoot",
                 "RightToeBase", "LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand", "RightShoulder", "RightArm",
                 "RightForeArm", "RightHand", "Head"]:
        text = text.replace(f"JOINT {name}\n", f"JOINT mixamorig:{name}\n")
    text = text.replace("ROOT Hips", "ROOT mixamorig:Hips")
    for name in ["LowerBack", "Spine1", "Spine", "Neck1", "Neck"]:
        text = text.replace(f"JOINT {name}\n", f"JOINT rig_{name}\n")
    return mocap.parse(text.encode())


@pytest.fixture(params=CLIPS, ids=lambda p: p.stem, scope="session")
def clip(request):
    """Every real clip: the bundled one, ``tests/data/`` and, when present, ``../shared/data/bvh``."""
    return load_quiet(request.param)


@pytest.fixture(scope="session")
def walk():
    return mocap.load(sample_path())


def pytest_terminal_summary(terminalreporter):
    """Say whether the corpus-wide tests ran on ``../shared``'s clips or only on the bundled ones."""
    shared = sorted(SHARED.glob("*.bvh"))
    if shared:
        terminalreporter.write_line(f"corpus-wide tests ran on {len(CLIPS)} clips ({len(shared)} from {SHARED})")
    else:
        terminalreporter.write_line(f"corpus-wide tests ran on the {len(CLIPS)} bundled clips only: {SHARED} is absent, "
                                    "so the tests of the shared corpus (Bandai, Xia, ...) were skipped")
