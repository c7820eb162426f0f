"""Retargeting throughput: the CMU walk (tiled) onto the Bandai skeleton (when ``../shared`` has
it) and the assimp one, feet kept planted; and onto the original work's smaller character."""

from pathlib import Path

import numpy as np
import pytest

import mocap
from bench.conftest import DATA, tiled, tiled_walk
from mocap.cli import sample_path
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


ONE_CORE = {"cmu_to_bandai": (None, TARGETS["bandai"]), "bandai_to_cmu": (TARGETS["bandai"], None),
            "cmu_to_table_5_1": (None, "table_5_1")}  # source, target (None: the bundled walk)


@pytest.mark.parametrize("plant", [True, False], ids=["planted", "free"])
@pytest.mark.parametrize("case", ONE_CORE)
def test_retarget_one_core(benchmark, threads, case, plant):
    """One thread, real clips tiled past 2,000 frames (the issue's bar: 200,000 frames/s)."""
    import warnings

    paths = [p for p in ONE_CORE[case] if p not in (None, "table_5_1")]
    if any(not p.exists() for p in paths):
        pytest.skip(f"{paths[0]} is not here")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mocap.BVHWarning)
        walk = mocap.load(sample_path())
        source, target = (walk if p is None else walk[:1] if p == "table_5_1" else mocap.load(p) for p in ONE_CORE[case])
    target = scaled(target, TABLE_5_1) if ONE_CORE[case][1] == "table_5_1" else target
    source = tiled(source, 2_000 if source.n_frames > 200 else 2_145)
    threads(1)
    retarget(source[:300], target, plant_feet=plant)
    out, report = benchmark.pedantic(retarget, args=(source, target), kwargs={"plant_feet": plant}, rounds=5, iterations=1)
    assert max(report["orientation_error_deg"].values()) < 1e-4
    assert not plant or all(t["reached"] == 1.0 for t in report["contacts"]["tasks"])
    assert out.n_frames == source.n_frames and np.isfinite(out.channels).all()
    benchmark.extra_info.update(frames=source.n_frames, case=case, plant=plant, frames_per_s=source.n_frames / benchmark.stats["min"])
