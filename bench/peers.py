"""The peers measured beside fabrik-mocap, behind one call each, plus a numpy-vectorised FK."""

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

PEERS = Path(__file__).resolve().parent / ".peers"  # environments of peers whose pins clash with ours


def read_pybvh(path):
    import pybvh

    return pybvh.read_bvh_file(path)


def read_bvhio(path):
    import bvhio

    return bvhio.readAsBvh(str(path))


def read_bvh(path):
    import bvh

    with open(path) as f:
        return bvh.Bvh(f.read())


def frames_of(peer, result):
    """Frame count a peer read (to check its result after timing)."""
    return {"pybvh": lambda r: r.frame_count, "bvhio": lambda r: r.FrameCount, "bvh": lambda r: r.nframes}[peer](result)


def _axis_matrices(axis, angles):
    """(F, 3, 3) rotations about coordinate ``axis`` by ``angles`` (F,) radians."""
    c, s = np.cos(angles), np.sin(angles)
    m = np.zeros(angles.shape + (3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    m[:, axis, axis] = 1.0
    m[:, i, i] = c
    m[:, j, j] = c
    m[:, i, j] = -s
    m[:, j, i] = s
    return m


def numpy_fk(motion):
    """Straight numpy FK: a Python loop over joints, arrays over frames. Returns (F, J, 3)."""
    sk = motion.skeleton
    n = motion.n_frames
    local = motion.local_translations
    pos = np.empty((n, sk.n_joints, 3))
    rot = np.empty((n, sk.n_joints, 3, 3))
    for j in range(sk.n_joints):
        r = np.broadcast_to(np.eye(3), (n, 3, 3))
        for col, axis in zip(sk.rot_cols[j], sk.rot_axes[j]):
            if col >= 0:
                r = r @ _axis_matrices(axis, np.deg2rad(motion.channels[:, col]))
        p = sk.parents[j]
        if p < 0:
            rot[:, j], pos[:, j] = r, local[:, j]
        else:
            rot[:, j] = rot[:, p] @ r
            pos[:, j] = pos[:, p] + np.einsum("fij,fj->fi", rot[:, p], local[:, j])
    return pos


def numpy_fabrik(start, targets, tolerance, max_iterations):
    """FABRIK vectorised over problems with numpy (a Python loop over joints and iterations).

    start: (B, n, 3); targets: (B, 3). Returns (positions, iterations, residual).
    """
    p = start.copy()
    lengths = np.linalg.norm(np.diff(p, axis=1), axis=2)
    base = p[:, 0].copy()
    n = p.shape[1]
    reach = lengths.sum(1)
    dist = np.linalg.norm(targets - base, axis=1)
    far = dist >= reach
    if far.any():  # unreachable: straight toward the target
        direction = (targets[far] - base[far]) / dist[far, None]
        along = np.concatenate([np.zeros((far.sum(), 1)), np.cumsum(lengths[far], 1)], 1)
        p[far] = base[far, None] + along[..., None] * direction[:, None]
    iterations = np.zeros(len(p), np.int64)
    active = ~far & (np.linalg.norm(p[:, -1] - targets, axis=1) > tolerance)
    for _ in range(max_iterations):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        q = p[idx]
        q[:, -1] = targets[idx]
        for i in range(n - 2, -1, -1):
            d = q[:, i] - q[:, i + 1]
            q[:, i] = q[:, i + 1] + d * (lengths[idx, i] / np.linalg.norm(d, axis=1))[:, None]
        q[:, 0] = base[idx]
        for i in range(n - 1):
            d = q[:, i + 1] - q[:, i]
            q[:, i + 1] = q[:, i] + d * (lengths[idx, i] / np.linalg.norm(d, axis=1))[:, None]
        p[idx] = q
        iterations[idx] += 1
        active[idx] = np.linalg.norm(q[:, -1] - targets[idx], axis=1) > tolerance
    return p, iterations, np.linalg.norm(p[:, -1] - targets, axis=1)


def peer_python(name, requirements):
    """The Python of ``bench/.peers/<name>``, an environment of its own with ``requirements`` (made
    on first use with venv and pip, so it needs the package index then); ``RuntimeError`` saying
    why where it cannot be made."""
    env = PEERS / name
    python = env / "bin" / "python"
    if not python.exists():
        try:
            subprocess.run([sys.executable, "-m", "venv", str(env)], check=True, capture_output=True)
            subprocess.run([str(python), "-m", "pip", "install", "-q", *requirements], check=True, capture_output=True, timeout=900)
        except (OSError, subprocess.SubprocessError) as e:
            shutil.rmtree(env, ignore_errors=True)
            detail = getattr(e, "stderr", b"") or b""
            raise RuntimeError(f"could not make its environment: {e} {detail.decode(errors='replace')[-300:]}") from e
    return python


def pyfabrik_solve(start, targets, tolerance, rounds=1):
    """pyfabrik in its own environment (``bench/pyfabrik_peer.py``). Returns (residuals (B,),
    seconds of the best of ``rounds`` solves of all, timed there: process start excluded)."""
    python = peer_python("pyfabrik", ["pyfabrik==0.4.0", "numpy<2"])
    with tempfile.TemporaryDirectory() as tmp:
        source, result = Path(tmp, "in.npz"), Path(tmp, "out.npz")
        np.savez(source, start=start, targets=targets, tolerance=tolerance, rounds=rounds)
        subprocess.run([str(python), str(Path(__file__).with_name("pyfabrik_peer.py")), str(source), str(result)], check=True)
        out = np.load(result)
        return out["residuals"], float(out["seconds"])


def ikpy_solve(targets):
    """ikpy (scipy optimisation over joint angles) on the 10-link chain of bench/test_chains.py:
    joint i turns about z for even i, y for odd i; straight along +x at rest. Returns residuals."""
    from ikpy.chain import Chain
    from ikpy.link import OriginLink, URDFLink

    links = [OriginLink()]
    for i in range(10):
        links.append(URDFLink(name=f"j{i}", origin_translation=[1.0 if i else 0.0, 0.0, 0.0], origin_orientation=[0, 0, 0],
                              rotation=[0, 0, 1] if i % 2 == 0 else [0, 1, 0]))
    links.append(URDFLink(name="tip", origin_translation=[1.0, 0.0, 0.0], origin_orientation=[0, 0, 0], joint_type="fixed"))
    chain = Chain(links, active_links_mask=[False] + [True] * 10 + [False])
    out = np.empty(len(targets))
    for b, t in enumerate(targets):
        angles = chain.inverse_kinematics(t)
        out[b] = np.linalg.norm(chain.forward_kinematics(angles)[:3, 3] - t)
    return out
