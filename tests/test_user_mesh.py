"""A user's mesh (OBJ, GLB) bound to the nearest bones moves with the clip."""

import numpy as np
import pytest

from conftest import needs_gl
from mocap.cli import main, sample_path
from mocap.rotations import quat_to_matrix
from viewer.mesh import carried_joints
from viewer.user_mesh import rest_channels

trimesh = pytest.importorskip("trimesh")
ALONG = (0.25, 0.75)  # where each bone's prism starts and ends, as fractions of the bone


def world(mesh, pose, k):
    """(V, 3) world positions of a bound mesh's vertices at frame ``k`` of ``pose``: each joint's
    matrix of the frame times the inverse of its bind matrix, blended by the weights."""
    m = np.zeros((len(pose.positions[k]), 4, 4))
    m[:, :3, :3], m[:, :3, 3], m[:, 3, 3] = quat_to_matrix(pose.rotations[k]), pose.positions[k], 1.0
    skinning = m @ np.linalg.inv(mesh.bind.astype(np.float64))
    blend = np.einsum("vk,vkij->vij", mesh.weights.astype(np.float64), skinning[mesh.joints])
    return np.einsum("vij,vj->vi", blend[:, :3, :3], mesh.positions.astype(np.float64)) + blend[:, :3, 3]


def bone_prisms(motion, radius):
    """A thin triangular prism along the middle half of every bone, modelled at rest, as a user's
    file would hold it: (vertices (V, 3), faces (T, 3), bones (V, 2) the (parent, child) each
    vertex lies along, t (V,) how far along)."""
    parents = motion.skeleton.parents
    carried = carried_joints(parents, motion.fk().positions)
    rest = motion.with_channels(rest_channels(motion, carried)).fk().positions[0]
    vertices, faces, bones, along = [], [], [], []
    for j in np.flatnonzero(carried):
        a, b = rest[parents[j]], rest[j]
        if np.linalg.norm(b - a) < 1e-9:
            continue
        axis = (b - a) / np.linalg.norm(b - a)
        u = np.cross(axis, [1.0, 0, 0] if abs(axis[0]) < 0.9 else [0, 1.0, 0])
        u /= np.linalg.norm(u)
        v = np.cross(axis, u)
        base = len(vertices)
        for t in ALONG:
            for angle in (0, 2 * np.pi / 3, 4 * np.pi / 3):
                vertices.append(a + t * (b - a) + radius * (np.cos(angle) * u + np.sin(angle) * v))
                bones.append((parents[j], j))
                along.append(t)
        faces += [(base, base + 2, base + 1), (base + 3, base + 4, base + 5)]
        for s in range(3):
            s1 = (s + 1) % 3
            faces += [(base + s, base + s1, base + 3 + s1), (base + s, base + 3 + s1, base + 3 + s)]
    return np.array(vertices), np.array(faces), np.array(bones), np.array(along)


@pytest.fixture
def prisms(walk, tmp_path):
    scale = np.ptp(walk.fk(slice(0, 1)).positions[0], axis=0).max()
    vertices, faces, bones, along = bone_prisms(walk, 1e-3 * scale)
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    paths = {ext: tmp_path / f"prisms.{ext}" for ext in ("obj", "glb")}
    for path in paths.values():
        mesh.export(path)
    return paths, faces, bones, along, scale


def check_follows(motion, path, faces, bones, along, scale):
    from viewer.user_mesh import bound_mesh

    user = bound_mesh(path, motion)
    assert user.triangles == len(faces) and len(user.positions) == len(bones)
    # weighted by distance: mostly by the joint its bone hangs from (but for the odd vertex of a
    # short bone lying nearer a neighbour: Bandai's right shoulder, 1 of 120), and alone where its
    # bone is long for its prism's thinness (short ones, fingers and toes, share near their joints;
    # so do some where bones lie side by side in the rest pose: Bandai's, all along one line)
    strongest = user.joints[np.arange(len(bones)), np.argmax(user.weights, axis=1)]
    assert (strongest == bones[:, 0]).mean() > 0.98
    rest = motion.with_channels(rest_channels(motion, carried_joints(motion.skeleton.parents, motion.fk().positions))).fk()
    long = np.linalg.norm(rest.positions[0][bones[:, 1]] - rest.positions[0][bones[:, 0]], axis=1) > 0.05 * scale
    own = (strongest == bones[:, 0]) & long & (user.weights[:, 0] > 1 - 1e-6)
    assert own.sum() > 0.75 * long.sum()
    frames = np.unique(np.array([0, motion.n_frames // 2, motion.n_frames - 1]))
    pose = motion.fk(frames)
    for k in range(len(frames)):
        a, b = pose.positions[k][bones[:, 0]], pose.positions[k][bones[:, 1]]
        on_bone = a + along[:, None] * (b - a)  # where the bone's point is in this frame
        off = np.linalg.norm(world(user, pose, k) - on_bone, axis=1)
        assert off[own].max() < 1.01e-3 * scale and off.max() < 0.02 * scale  # shared: 0.014 at most (Bandai)


@pytest.mark.parametrize("ext", ["obj", "glb"])
def test_a_mesh_modelled_at_rest_follows_the_bones(walk, prisms, ext):
    paths, *rest = prisms
    check_follows(walk, paths[ext], *rest)


def test_every_corpus_clip_carries_a_mesh(clip, tmp_path):
    """Bandai's 6-channel joints included: their bones' lengths come from the position channels."""
    scale = np.ptp(clip.fk(slice(0, 1)).positions[0], axis=0).max()
    vertices, faces, bones, along = bone_prisms(clip, 1e-3 * scale)
    trimesh.Trimesh(vertices, faces, process=False).export(tmp_path / "prisms.obj")
    check_follows(clip, tmp_path / "prisms.obj", faces, bones, along, scale)


def test_a_bad_mesh_file_is_a_clear_error(walk, tmp_path, capsys):
    from viewer.user_mesh import bound_mesh

    bad = tmp_path / "bad.obj"
    bad.write_text("this is not a mesh\n")
    with pytest.raises(ValueError, match="bad.obj"):
        bound_mesh(bad, walk)
    with pytest.raises(ValueError, match="no such file"):
        bound_mesh(tmp_path / "missing.obj", walk)
    assert main(["render", str(sample_path()), "--frames", "0:1", "--mesh", str(bad), "-o", str(tmp_path / "x.png")]) != 0
    assert "bad.obj" in capsys.readouterr().err


@needs_gl
def test_cli_renders_the_users_mesh(prisms, tmp_path, capsys):
    paths, faces, *_ = prisms
    out = tmp_path / "user.png"
    assert main(["render", str(sample_path()), "--frames", "300:301", "--size", "320x240", "--mesh", str(paths["glb"]),
                 "-o", str(out)]) == 0
    assert out.exists() and f"{len(faces)} triangles" in capsys.readouterr().out
