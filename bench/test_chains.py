"""Single-chain FABRIK on the peer target sets: solves per second, iterations, share reached.

A chain of 10 unit links (reach L = 10, base at the origin, cold starts straight along +x),
tolerance 1e-3 L, at most 50 iterations:
(a) targets from forward kinematics of random joint angles (joint i about z for even i, y for odd);
(b) targets uniform in the ball of radius 0.98 L;
(c) a 300-step Lissajous path between 0.3 L and 0.9 L, solved with warm starts (3D and planar).
"""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import mocap
from bench import peers

N_LINKS, L = 10, 10.0
TOL = 1e-3 * L
N_TARGETS = 3000


def straight(n_chains):
    chain = np.zeros((n_chains, N_LINKS + 1, 3))
    chain[:, :, 0] = np.arange(N_LINKS + 1)
    return chain


def targets_fk(n, rng):
    angles = rng.uniform(-np.pi, np.pi, (n, N_LINKS))
    pos = np.zeros((n, 3))
    rot = Rotation.identity(n)
    for i in range(N_LINKS):
        rot = rot * Rotation.from_euler("z" if i % 2 == 0 else "y", angles[:, i, None])
        pos = pos + rot.apply([1.0, 0.0, 0.0])
    return pos


def targets_ball(n, rng):
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True) * 0.98 * L * rng.uniform(0, 1, (n, 1)) ** (1 / 3)


def lissajous(n_chains, planar, steps=300):
    """(steps, n_chains, 3): each chain its own phase; radius between 0.3 L and 0.9 L."""
    t = np.linspace(0, 2 * np.pi, steps)[:, None] + np.linspace(0, 1, n_chains)[None]
    radius = L * (0.6 + 0.3 * np.sin(3 * t))
    x, y = np.cos(2 * t), np.sin(t)
    z = np.zeros_like(t) if planar else 0.5 * np.sin(5 * t)
    d = np.stack([x, y, z], axis=-1)
    return d / np.linalg.norm(d, axis=-1, keepdims=True) * radius[..., None]


SETS = {"a_fk": targets_fk, "b_ball": targets_ball}


def _record(benchmark, n_solves, iterations, residual):
    benchmark.extra_info.update(solves_per_s=n_solves / benchmark.stats["min"], mean_iterations=float(np.mean(iterations)),
                                reached=float(np.mean(residual <= TOL * (1 + 1e-12))))


@pytest.mark.parametrize("n_threads", [1, 2])
@pytest.mark.parametrize("target_set", SETS)
def test_chains_fabrik_mocap(benchmark, threads, target_set, n_threads):
    targets = SETS[target_set](N_TARGETS, np.random.default_rng(1))
    start = straight(N_TARGETS)
    threads(n_threads)
    sol = benchmark.pedantic(mocap.solve_chains, args=(start, targets), kwargs={"tolerance": TOL, "max_iterations": 50},
                             rounds=20, iterations=1, warmup_rounds=1)
    assert np.allclose(np.linalg.norm(sol.positions[:, -1] - targets, axis=1), sol.residual)
    _record(benchmark, N_TARGETS, sol.iterations, sol.residual)


@pytest.mark.parametrize("n_threads", [1, 2])
@pytest.mark.parametrize("planar", [False, True], ids=["3d", "planar"])
@pytest.mark.parametrize("n_chains", [1, 64])
def test_paths_fabrik_mocap(benchmark, threads, n_chains, planar, n_threads):
    targets = lissajous(n_chains, planar)
    threads(n_threads)
    sol = benchmark.pedantic(mocap.solve_chains, args=(straight(n_chains), targets),
                             kwargs={"tolerance": TOL, "max_iterations": 50}, rounds=10, iterations=1, warmup_rounds=1)
    assert np.allclose(np.linalg.norm(sol.positions[..., -1, :] - targets, axis=-1), sol.residual)
    _record(benchmark, targets.shape[0] * n_chains, sol.iterations, sol.residual)


@pytest.mark.parametrize("target_set", SETS)
def test_chains_numpy(benchmark, target_set):
    targets = SETS[target_set](N_TARGETS, np.random.default_rng(1))
    pos, its, res = benchmark.pedantic(peers.numpy_fabrik, args=(straight(N_TARGETS), targets, TOL, 50), rounds=3, iterations=1)
    np.testing.assert_allclose(np.linalg.norm(np.diff(pos, axis=1), axis=2), 1.0, rtol=1e-9)
    _record(benchmark, N_TARGETS, its, res)


@pytest.mark.parametrize("target_set", SETS)
def test_chains_pyfabrik(benchmark, target_set):
    pytest.importorskip("pyfabrik")
    try:
        peers.pyfabrik_solve(straight(1), np.ones((1, 3)), TOL)
    except AttributeError as e:  # vectormath predates numpy 2
        pytest.skip(f"pyfabrik does not run with numpy {np.__version__} ({e}); it needs its own environment")
    targets = SETS[target_set](300, np.random.default_rng(1))
    res = benchmark.pedantic(peers.pyfabrik_solve, args=(straight(300), targets, TOL), rounds=1, iterations=1)
    _record(benchmark, 300, [np.nan], res)


ARM_LENGTHS = (3.0, 2.5, 1.0)


def _arm_problems(n=3000):
    start = np.zeros((n, 4, 3))
    start[:, 1:, 2] = np.cumsum(ARM_LENGTHS)
    rng = np.random.default_rng(2)
    v = rng.normal(size=(n, 3))
    targets = v / np.linalg.norm(v, axis=1, keepdims=True) * 5.0 * rng.uniform(0, 1, (n, 1)) ** (1 / 3)
    return start, targets


@pytest.mark.parametrize("limited", [False, True], ids=["free", "limited"])
def test_arm_fabrik_mocap(benchmark, threads, limited):
    """A humanoid arm (shoulder cone, elbow hinge, wrist two-axis cone) against the same arm free,
    1 thread, 50 iterations each: the cost per solve of the limits."""
    start, targets = _arm_problems()
    threads(1)
    limits = ([mocap.Limit.cone_deg(80, 60, 30, 90), mocap.Limit.hinge_deg(0, 140), mocap.Limit.cone_deg(60, 20, 60, 20)]
              if limited else None)
    sol = benchmark.pedantic(mocap.solve_chains, args=(start, targets),
                             kwargs={"tolerance": 5e-3, "max_iterations": 50, "limits": limits},
                             rounds=10, iterations=1, warmup_rounds=1)
    assert np.allclose(np.linalg.norm(np.diff(sol.positions, axis=1), axis=2), ARM_LENGTHS)
    _record(benchmark, len(targets), sol.iterations, sol.residual)
    benchmark.extra_info["us_per_iteration"] = benchmark.stats["min"] / max(sol.iterations.sum(), 1) * 1e6


@pytest.mark.parametrize("target_set", SETS)
def test_chains_ikpy(benchmark, target_set):
    pytest.importorskip("ikpy")
    targets = SETS[target_set](100, np.random.default_rng(1))
    res = benchmark.pedantic(peers.ikpy_solve, args=(targets,), rounds=1, iterations=1)
    _record(benchmark, 100, [np.nan], res)
