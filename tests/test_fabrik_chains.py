"""Single-chain FABRIK: against a plain reference, and its invariants over many random problems."""

import numpy as np
import pytest

import mocap
from fabrik_reference import fabrik
from mocap.kernels import fabrik as kernel

rng = np.random.default_rng(11)


def random_chains(n_chains, n_points, bend=0.6):
    """Random bent chains with bone lengths in [0.5, 1.5], base at the origin."""
    steps = rng.normal(size=(n_chains, n_points - 1, 3)) * bend + [1.0, 0.0, 0.0]
    steps *= (rng.uniform(0.5, 1.5, (n_chains, n_points - 1)) / np.linalg.norm(steps, axis=2))[..., None]
    return np.concatenate([np.zeros((n_chains, 1, 3)), np.cumsum(steps, axis=1)], axis=1)


def in_ball(n, radius):
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True) * radius * rng.uniform(0, 1, (n, 1)) ** (1 / 3)


def reach(chains):
    return np.linalg.norm(np.diff(chains, axis=1), axis=2).sum(1)


def test_matches_the_reference_where_plain_fabrik_converges():
    chains = random_chains(300, 6)
    targets = in_ball(300, 1.0) * reach(chains)[:, None] * 0.7
    sol = mocap.solve_chains(chains, targets, tolerance=1e-6, max_iterations=200)
    compared = 0
    for b in range(300):
        ref, its, res = fabrik(chains[b], targets[b], 1e-6, 200)
        if its == sol.iterations[b]:  # the kernel took no restart: it must be plain FABRIK exactly
            np.testing.assert_allclose(sol.positions[b], ref, rtol=0, atol=1e-9)
            assert abs(sol.residual[b] - res) < 1e-9
            compared += 1
    assert compared >= 270


def test_invariants_over_thousands_of_problems():
    chains = random_chains(3000, 8)
    r = reach(chains)
    targets = in_ball(3000, 1.2) * r[:, None]  # about 40% unreachable
    sol = mocap.solve_chains(chains, targets, tolerance=1e-6, max_iterations=50)
    lengths = np.linalg.norm(np.diff(chains, axis=1), axis=2)
    new_lengths = np.linalg.norm(np.diff(sol.positions, axis=1), axis=2)
    np.testing.assert_allclose(new_lengths, lengths, rtol=1e-9)
    np.testing.assert_array_equal(sol.positions[:, 0], chains[:, 0])
    d = np.linalg.norm(targets, axis=1)
    reachable = d < r
    assert (sol.residual[reachable] <= 1e-6).all()
    np.testing.assert_allclose(sol.residual[~reachable], d[~reachable] - r[~reachable], rtol=1e-9, atol=1e-12)
    end = sol.positions[:, -1]
    np.testing.assert_allclose(sol.residual, np.linalg.norm(end - targets, axis=1), atol=1e-12)
    # Unreachable chains end straight toward the target.
    direction = targets[~reachable] / d[~reachable, None]
    steps = np.diff(sol.positions[~reachable], axis=1)
    np.testing.assert_allclose(steps / np.linalg.norm(steps, axis=2, keepdims=True), np.broadcast_to(
        direction[:, None], steps.shape), atol=1e-9)


def test_near_full_extension_every_target_is_reached_in_50_iterations():
    """The peer target set (b): 10 unit links straight along +x, targets in the ball of 0.98 L."""
    chains = np.zeros((2000, 11, 3))
    chains[:, :, 0] = np.arange(11)
    targets = in_ball(2000, 9.8)
    sol = mocap.solve_chains(chains, targets, tolerance=1e-2, max_iterations=50)
    assert (sol.residual <= 1e-2).all()
    assert (sol.iterations <= 50).all()
    np.testing.assert_allclose(np.linalg.norm(np.diff(sol.positions, axis=1), axis=2), 1.0, rtol=1e-9)


def test_degenerate_cases():
    straight = np.zeros((1, 5, 3))
    straight[0, :, 0] = np.arange(5)
    # Singularity: straight chain, target on its own line inside the reach.
    sol = mocap.solve_chains(straight, [[2.5, 0.0, 0.0]], tolerance=1e-9)
    assert sol.residual[0] <= 1e-9
    # Target behind the base on the line, and at the base itself.
    for target in ([-1.0, 0.0, 0.0], [0.0, 0.0, 0.0]):
        sol = mocap.solve_chains(straight, [target], tolerance=1e-6, max_iterations=200)
        assert sol.residual[0] <= 1e-6 and np.isfinite(sol.positions).all()
    # Exactly at full reach: straight, residual ~0.
    sol = mocap.solve_chains(straight, [[0.0, 4.0, 0.0]], tolerance=1e-9)
    assert sol.residual[0] < 1e-12 and sol.iterations[0] == 0
    # Coincident points along the way (after one FABRIK step) do not make NaNs.
    folded = np.array([[[0, 0, 0], [1, 0, 0], [0, 0, 0], [1, 0, 0]]], float)
    sol = mocap.solve_chains(folded, [[0.5, 0.5, 0.0]], tolerance=1e-6)
    assert np.isfinite(sol.positions).all() and sol.residual[0] <= 1e-6


def test_paths_are_warm_started():
    chains = random_chains(4, 6)
    t = np.linspace(0, 2 * np.pi, 300)
    path = np.stack([3 * np.cos(t), 2 * np.sin(2 * t), 1 + 0 * t], axis=1)
    targets = np.repeat(path[:, None], 4, axis=1)
    sol = mocap.solve_chains(chains, targets, tolerance=1e-6)
    assert sol.positions.shape == (300, 4, 6, 3) and sol.iterations.shape == (300, 4)
    assert (sol.residual <= 1e-6).all()
    assert sol.iterations[1:].mean() < 6  # each step starts from the previous solution
    jumps = np.linalg.norm(np.diff(sol.positions, axis=0), axis=-1).max()
    assert jumps < 1.0  # a smooth path gives a smooth motion, no re-folding


def test_jitted_and_plain_python_agree():
    chains = random_chains(5, 5)
    targets = in_ball(5, 3.0)
    outs = []
    for fn in (kernel.solve_chains, kernel.solve_chains.py_func):
        out, its, res, status = np.empty((1,) + chains.shape), np.empty((1, 5), np.int64), np.empty((1, 5)), np.empty(5, np.int64)
        fn(out, its, res, status, chains, targets[None], targets[None, :0], 1e-8, 0.0, 50, 0.0)
        assert (status == 0).all()
        outs.append((out, its, res))
    np.testing.assert_allclose(outs[0][0], outs[1][0], atol=1e-9)
    np.testing.assert_array_equal(outs[0][1], outs[1][1])


@pytest.mark.parametrize("bad,match", [
    (dict(positions=np.zeros((2, 3, 3))), "zero length"),
    (dict(targets=np.full((2, 3), np.nan)), "targets must be finite"),
    (dict(targets=np.zeros((3, 3))), "targets must have shape"),
    (dict(tolerance=0.0), "tolerance must be > 0"),
    (dict(max_iterations=0), "max_iterations"),
    (dict(positions=np.zeros((2, 1, 3))), "n >= 2"),
])
def test_bad_inputs_are_clear_errors(bad, match):
    args = dict(positions=random_chains(2, 3), targets=np.ones((2, 3)), tolerance=1e-3)
    args.update(bad)
    with pytest.raises(ValueError, match=match):
        mocap.solve_chains(args.pop("positions"), args.pop("targets"), **args)


def test_a_chain_solves_alike_alone_on_the_calling_thread_and_in_a_batch():
    """Each chain is prepared on its own (its base, its scale) inside the kernels, and fewer than
    ``chains.FEW`` solves run on the calling thread (``kernels.fabrik.solve_few``): a chain alone,
    or moved and sized by powers of two, gives the batch's result bit for bit."""
    chains, targets = random_chains(40, 6), in_ball(40, 4.0)
    chains[::3] *= 2.0 ** 40
    targets[::3] *= 2.0 ** 40
    batch = mocap.solve_chains(chains, targets, tolerance=1e-6)
    for b in (0, 1, 17):
        for one in (mocap.solve_chains(chains[b:b + 1], targets[b:b + 1], tolerance=1e-6),
                    mocap.solve_chains(chains[[b, b, b]], targets[[b, b, b]], tolerance=1e-6)):
            np.testing.assert_array_equal(one.positions[0], batch.positions[b])
            assert one.iterations[0] == batch.iterations[b] and one.residual[0] == batch.residual[b]


@pytest.mark.parametrize("n_chains", [24, 64 * kernel.LANE_SPAN], ids=["in pairs", "in lanes"])
def test_chains_solved_together_give_each_one_alone(n_chains):
    """A batch's chains are solved in pairs (``kernels.fabrik.solve_pair``: spans of fewer than
    ``LANE_SPAN`` chains) or in lanes (``_span_in_lanes``: 64 spans of ``LANE_SPAN``), iterating
    together while their partners iterate: partners of every kind (out of reach, reached at the
    start, near full extension and restarted, at the end of a long solve; along paths, with poles)
    give what each gives alone, bit for bit."""
    chains = random_chains(n_chains, 7)
    length = reach(chains)[:, None]
    targets = in_ball(n_chains, 1.0) * length
    targets[1::4] = chains[1::4, 0] + (chains[1::4, -1] - chains[1::4, 0]) * 3.0  # out of reach
    targets[2::8] = chains[2::8, -1]  # reached at the start
    ends = rng.normal(size=(n_chains, 3))
    targets[3::4] = ends[3::4] / np.linalg.norm(ends[3::4], axis=1, keepdims=True) * 0.999 * length[3::4]  # near full extension
    path = targets + np.linspace(0, 0.3, 5)[:, None, None] * rng.normal(size=(5, n_chains, 3))
    for kwargs in (dict(targets=targets, tolerance=1e-9, max_iterations=300), dict(targets=path, tolerance=1e-6),
                   dict(targets=path, tolerance=1e-6, poles=path[::-1] + 2.0)):
        batch = mocap.solve_chains(chains, **kwargs)
        assert len(set(batch.iterations.ravel())) > 4
        for b in range(n_chains):
            one = mocap.solve_chains(chains[b:b + 1], **{k: v[..., b:b + 1, :] if k in ("targets", "poles") else v for k, v in kwargs.items()})
            np.testing.assert_array_equal(one.positions[..., 0, :, :], batch.positions[..., b, :, :])
            np.testing.assert_array_equal(one.iterations[..., 0], batch.iterations[..., b])
            np.testing.assert_array_equal(one.residual[..., 0], batch.residual[..., b])


def test_lanes_plain_python_body_gives_the_kernel():
    """``_span_in_lanes``' plain Python body (its helpers jitted) deals, judges and settles as the
    kernel does: the same iterations and statuses, a chain not ready among them, and the same
    solutions to rounding (the kernel contracts products into fused multiply-adds)."""
    chains = random_chains(2 * kernel.LANE_SPAN, 6)
    targets = (in_ball(len(chains), 1.0) * reach(chains)[:, None])[None]
    chains[5, 2] = np.nan
    got = []
    for solve in (kernel._span_in_lanes, kernel._span_in_lanes.py_func):
        out, iterations, residuals = np.zeros((1,) + chains.shape), np.zeros((1, len(chains)), np.int64), np.zeros((1, len(chains)))
        status = np.zeros(len(chains), np.int64)
        solve(out, iterations, residuals, status, chains, targets, np.empty((0, len(chains), 3)), 1e-6, 50, 0.0, 0, len(chains))
        got.append((out, iterations, residuals, status))
    for a, b in zip(*got):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-13)
    np.testing.assert_array_equal(got[0][1], got[1][1])
    assert got[0][3][5] != 0 and (got[0][1] > 0).sum() > len(chains) // 2


def test_the_first_chain_failing_a_check_is_named():
    chains = random_chains(6, 4)
    chains[3, 2] = chains[3, 1]
    with pytest.raises(ValueError, match=r"^bone 1 of chain 3 has zero length \(joints 1 and 2 coincide\)$"):
        mocap.solve_chains(chains, np.ones((6, 3)), tolerance=1e-3)
    chains[5, 0, 1] = np.nan  # a non-finite position comes before a zero-length bone, in any chain
    with pytest.raises(ValueError, match=r"^positions must be finite; found nan at index \(5, 0, 1\)$"):
        mocap.solve_chains(chains, np.ones((6, 3)), tolerance=1e-3)


def test_pole_turns_the_middle_joint_and_keeps_the_rest():
    arm = np.array([[[0.0, 0, 0], [1.0, 0.3, 0], [2.0, 0, 0]]] * 200)
    targets = in_ball(200, 1.5)
    poles = rng.normal(size=(200, 3)) * 3
    free = mocap.solve_chains(arm, targets, tolerance=1e-9)
    posed = mocap.solve_chains(arm, targets, tolerance=1e-9, poles=poles)
    np.testing.assert_allclose(posed.positions[:, [0, 2]], free.positions[:, [0, 2]], atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(np.diff(posed.positions, axis=1), axis=2), np.hypot(1.0, 0.3), rtol=1e-12)
    base, elbow, end = posed.positions[:, 0], posed.positions[:, 1], posed.positions[:, 2]
    u = (end - base) / np.linalg.norm(end - base, axis=1, keepdims=True)

    def off_axis(q):
        v = q - base
        return v - np.einsum("ij,ij->i", v, u)[:, None] * u

    e, p = off_axis(elbow), off_axis(poles)
    cos = np.einsum("ij,ij->i", e, p) / (np.linalg.norm(e, axis=1) * np.linalg.norm(p, axis=1))
    np.testing.assert_allclose(cos, 1.0, atol=1e-9)  # same half-plane as the pole
