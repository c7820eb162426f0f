"""Retargeting throughput: the CMU walk (tiled) onto the Bandai skeleton (when ``../shared`` has
it) and the assimp one, feet kept planted; and onto the original work's smaller character."""

from pathlib import Path

import numpy as np
import pytest

import mocap
from bench.conftest import DATA, tiled_walk
from mocap.retarget import TABLE_5_1, retarget, scaled

SHARED = Path(__file__).resolve().parent.parent.parent / "shared" / "data" / "bvh"
TARGETS = {"bandai": SHARED / "bandai1_walk_normal_001.bvh", "assimp": DATA / "assimp_boxing-toes.bvh", "table_5_1": None}


@pytest.mark.parametrize("n_frames", [1_000, 10_000, 100_000])
@pytest.mark.parametrize("target_name", TARGETS)
def test_retarget_feet_planted(benchmark, threads, target_name, n_frames):
    path = TARGETS[target_name]
    if path is not None and not path.exists():
        pytest.skip(f"{path} is not here")
    walk = tiled_walk(n_frames)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mocap.BVHWarning)
        target = scaled(walk[:1], TABLE_5_1) if path is None else mocap.load(path)
    threads(2)
    retarget(walk[:600], target)
    out, report = benchmark.pedantic(retarget, args=(walk, target), rounds=1 if n_frames >= 100_000 else 3, iterations=1)
    assert max(report["bone_direction_error_deg"].values()) < 1e-4
    assert all(t["reached"] == 1.0 for t in report["contacts"]["tasks"])
    assert out.n_frames == n_frames and np.isfinite(out.channels).all()
    benchmark.extra_info.update(frames=n_frames, target=target_name, frames_per_s=n_frames / benchmark.stats["min"])
