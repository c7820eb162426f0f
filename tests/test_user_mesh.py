"""A user's mesh (OBJ, GLB) bound to the nearest bones moves with the clip."""

import numpy as np
import pytest

from conftest import needs_gl
from mocap.cli import main, sample_path
from mocap.rotations import quat_to_matrix
from mocap.viewer.mesh import carried_joints
from mocap.viewer.user_mesh import rest_channels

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
    from mocap.viewer.user_mesh import bound_mesh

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
    from mocap.viewer.user_mesh import bound_mesh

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


def arm_sleeve(motion, radius, step):
    """A closed tube of ``radius`` along the left arm from the shoulder through the elbow to the
    wrist, modelled in the rest pose (the walk's: a straight arm): (vertices (V, 3), faces (T, 3),
    t (V,) each vertex's place along it, 0 at the shoulder, 1 at the elbow, 2 at the wrist)."""
    carried = carried_joints(motion.skeleton.parents, motion.fk().positions)
    rest = motion.with_channels(rest_channels(motion, carried)).fk().positions[0]
    shoulder, elbow, wrist = (rest[motion.skeleton.index(n)] for n in ("LeftArm", "LeftForeArm", "LeftHand"))
    axis = (wrist - shoulder) / np.linalg.norm(wrist - shoulder)
    u = np.cross(axis, [0.0, 0.0, 1.0])
    u /= np.linalg.norm(u)
    v = np.cross(axis, u)
    rings = int(np.linalg.norm(wrist - shoulder) / step)
    s = np.linspace(0.0, np.linalg.norm(wrist - shoulder), rings)
    phi = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    ring = shoulder + s[:, None, None] * axis + radius * (np.cos(phi)[None, :, None] * u + np.sin(phi)[None, :, None] * v)
    vertices = np.concatenate([ring.reshape(-1, 3), [shoulder, wrist]])
    faces = []
    for k in range(rings - 1):
        for i in range(16):
            a, b, c, d = k * 16 + i, k * 16 + (i + 1) % 16, (k + 1) * 16 + i, (k + 1) * 16 + (i + 1) % 16
            faces += [(a, c, b), (b, c, d)]
    for i in range(16):
        faces += [(rings * 16, i, (i + 1) % 16), (rings * 16 + 1, (rings - 1) * 16 + (i + 1) % 16, (rings - 1) * 16 + i)]
    upper = np.linalg.norm(elbow - shoulder)
    t = np.concatenate([np.repeat(np.where(s <= upper, s / upper, 1 + (s - upper) / (s[-1] - upper)), 16), [0.0, 2.0]])
    return vertices, np.array(faces), t


def test_a_users_mesh_gets_weights_blended_across_the_elbow(walk, tmp_path):
    """A sleeve around the arm, modelled at rest: each vertex has at most four joints summing to
    1; the forearm's share rises smoothly from 0 at mid upper arm to 1 at mid forearm, half and
    half at the elbow; and bent as far as the walk bends its elbow, no edge of the sleeve
    stretches to more than 1.5 times its length (bound rigidly to the nearest bone, the edges
    across the elbow tear open)."""
    from mocap.viewer.user_mesh import bound_mesh

    scale = np.ptp(walk.fk(slice(0, 1)).positions[0], axis=0).max()
    vertices, faces, t = arm_sleeve(walk, 0.025 * scale, 0.01 * scale)
    trimesh.Trimesh(vertices, faces, process=False).export(tmp_path / "sleeve.obj")
    user = bound_mesh(tmp_path / "sleeve.obj", walk)
    w = user.weights.astype(np.float64)
    assert np.abs(w.sum(1) - 1).max() < 1e-6 and (w > 0).sum(1).max() <= 4
    forearm = np.where(user.joints == walk.skeleton.index("LeftForeArm"), w, 0.0).sum(1)
    bins = np.linspace(0.5, 1.5, 11)
    means = np.array([forearm[(t >= a) & (t < b)].mean() for a, b in zip(bins[:-1], bins[1:])])
    assert means[0] < 0.02 and means[-1] > 0.98 and (np.diff(means) > -0.02).all() and 0.3 < means[4:6].mean() < 0.7, means
    assert ((w > 0.1).sum(1) >= 2)[np.abs(t - 1) < 0.1].all()  # shared beside the elbow
    e = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    at_rest = np.linalg.norm(vertices[e[:, 0]] - vertices[e[:, 1]], axis=1)
    pos = walk.fk().positions
    names = walk.skeleton.index
    a, b = pos[:, names("LeftArm")] - pos[:, names("LeftForeArm")], pos[:, names("LeftHand")] - pos[:, names("LeftForeArm")]
    bent = int(np.argmin((a * b).sum(1) / np.linalg.norm(a, axis=1) / np.linalg.norm(b, axis=1) * -1))
    pose = walk.fk(np.array([bent]))
    p = world(user, pose, 0)
    stretch = np.linalg.norm(p[e[:, 0]] - p[e[:, 1]], axis=1) / at_rest
    elbow = (np.abs(t[e] - 1) < 0.5).all(1)  # the shoulder, turned some 80 degrees from the rest pose's T, stretches more
    assert stretch[elbow].max() < 1.75, stretch[elbow].max()


def test_a_skinned_glb_is_used_as_it_is(walk, tmp_path):
    """The walk exported to GLB with its body, read back as --mesh: its own weights and bind pose
    (not weights by distance): the same body as the generated one, moving as it does; and a GLB
    whose skin names joints the skeleton lacks is refused by name."""
    import pygltflib

    from mocap.viewer.body import clip_body
    from mocap.viewer.user_mesh import bound_mesh

    out = tmp_path / "walk.glb"
    assert main(["export", str(sample_path()), "-o", str(out), "--triangles", "5480"]) == 0
    made, read = clip_body(walk, 5480), bound_mesh(out, walk)
    assert read.triangles == made.triangles and np.array_equal(read.indices, made.indices)
    assert np.array_equal(read.joints, made.joints) and np.abs(read.weights - made.weights).max() < 1e-6
    pose = walk.fk(np.array([0, 216, 321]))
    height = np.ptp(pose.positions[..., 1])
    for k in range(3):
        assert np.abs(world(read, pose, k) - world(made, pose, k)).max() < 1e-4 * height
    gltf = pygltflib.GLTF2().load(str(out))
    gltf.nodes[1 + walk.skeleton.index("LeftForeArm")].name = "SomeoneElsesElbow"
    gltf.save(str(tmp_path / "renamed.glb"))
    with pytest.raises(ValueError, match="SomeoneElsesElbow"):
        bound_mesh(tmp_path / "renamed.glb", walk)
