"""The generated body and its skinning, judged from the mesh alone: its triangle count, its
weights, closed parts, and, posed here by linear-blend skinning written for this test (each
joint's FK matrix times the inverse of its bind matrix, blended by the weights), a surface that
neither tears nor lets a bone out at the most bent knees and elbows of real clips."""

import numpy as np
import pytest

import mocap
from conftest import SHARED, load_quiet, needs_gl
from motion_measures import ancestors
from mocap.cli import sample_path
from mocap.humanoid import humanoid
from mocap.rotations import quat_to_matrix
from mocap.viewer.body import clip_body

COUNTS = [5480, 5546, 5604, 5658, 10100, 12000, 33333, 250_000, 1_000_000]  # the original work's, and up to a million
BANDAI = SHARED / "bandai1_walk_normal_001.bvh"


def unmapped_walk():
    """The bundled walk with every joint renamed ``b0``, ``b1``...: no humanoid mapping fits it."""
    lines, k = [], 0
    for line in sample_path().read_text().splitlines():
        head = line.split()
        if head and head[0] in ("ROOT", "JOINT"):
            line = line.replace(head[1], f"b{k}")
            k += 1
        lines.append(line)
    return mocap.parse(("\n".join(lines) + "\n").encode())


def posed(mesh, positions, rotations):
    """(V, 3) the mesh's vertices at a frame of joints (J, 3), (J, 4) (w, x, y, z)."""
    m = np.zeros((len(positions), 4, 4))
    m[:, :3, :3], m[:, :3, 3], m[:, 3, 3] = quat_to_matrix(rotations), positions, 1.0
    skinning = m @ np.linalg.inv(mesh.bind.astype(np.float64))
    blend = np.einsum("vk,vkij->vij", mesh.weights.astype(np.float64), skinning[mesh.joints])
    return np.einsum("vij,vj->vi", blend[:, :3, :3], mesh.positions.astype(np.float64)) + blend[:, :3, 3]


def winding(points, vertices, faces):
    """(P,) how many times the closed surfaces wind around each point (P, 3): 1 inside one part,
    2 where two overlap, 0 outside (the solid angle of every triangle, Van Oosterom and Strackee)."""
    total = np.zeros(len(points))
    tri = vertices[faces.astype(np.int64)]
    for k, q in enumerate(points):
        a, b, c = (tri[:, i] - q for i in range(3))
        la, lb, lc = (np.linalg.norm(x, axis=1) for x in (a, b, c))
        det = np.einsum("ij,ij->i", a, np.cross(b, c))
        den = la * lb * lc + np.einsum("ij,ij->i", a, b) * lc + np.einsum("ij,ij->i", a, c) * lb + np.einsum("ij,ij->i", b, c) * la
        total[k] = 2 * np.arctan2(det, den).sum() / (4 * np.pi)
    return total


def edges(faces):
    """(E, 2) every triangle's edges, each as (smaller, larger) vertex index."""
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]).astype(np.int64)
    return np.sort(e, axis=1)


@pytest.fixture(scope="module")
def walk_body(walk):
    return clip_body(walk, 5480)


@pytest.mark.parametrize("triangles", COUNTS)
def test_the_body_has_the_triangles_asked_for(walk, triangles):
    mesh = clip_body(walk, triangles)
    assert abs(mesh.triangles - triangles) <= 0.01 * triangles
    assert mesh.indices.max() < len(mesh.positions) and np.isfinite(mesh.positions).all()


@pytest.mark.parametrize("name", ["bandai", "unmapped"])
@pytest.mark.parametrize("triangles", [5480, 12000, 1_000_000])
def test_other_skeletons_get_the_triangles_asked_for(name, triangles):
    if name == "bandai" and not BANDAI.exists():
        pytest.skip("needs the Bandai clips of ../shared")
    clip = load_quiet(BANDAI) if name == "bandai" else unmapped_walk()
    assert abs(clip_body(clip, triangles).triangles - triangles) <= 0.01 * triangles


def test_weights_are_four_at_most_summing_to_one_and_blend_at_the_knee(walk, walk_body):
    w, j = walk_body.weights.astype(np.float64), walk_body.joints
    assert w.shape[1] == 4 and (w >= 0).all() and np.abs(w.sum(1) - 1).max() < 1e-6
    assert ((j >= 0) & (j < walk.skeleton.n_joints)).all()
    shared = (w > 0.05).sum(1)
    assert (shared >= 2).mean() > 0.1 and (shared >= 3).any()  # blended along limbs and spine; three at the shoulders
    # along the left leg, the shin's share rises smoothly from 0 above the knee to 1 below it
    body, bind = humanoid(walk.skeleton), walk_body.bind[:, :3, 3]
    hip, knee = body.joint("left_hip"), body.joint("left_knee")
    leg = np.where(w > 0, np.isin(j, [hip, knee]), True).all(1)  # moved by the thigh and the shin alone
    p = walk_body.positions.astype(np.float64)
    axis = bind[knee] - bind[hip]
    t = (p - bind[hip]) @ axis / (axis @ axis)  # 0 at the hip, 1 at the knee
    shin = np.where(j == knee, w, 0.0).sum(1)
    bins = np.linspace(0.6, 1.4, 9)
    means = [shin[leg & (t >= lo) & (t < hi)].mean() for lo, hi in zip(bins[:-1], bins[1:])]
    assert means[0] < 0.01 and means[-1] > 0.99 and np.all(np.diff(means) > -1e-9) and 0.2 < means[4] < 0.8, means


def test_every_part_is_a_closed_surface_wound_outward(walk_body):
    """Each edge is shared by exactly two triangles, once in each direction, and the volume the
    surface encloses is positive (faces wound counter-clockwise seen from outside)."""
    f = walk_body.indices.astype(np.int64)
    _, counts = np.unique(edges(f), axis=0, return_counts=True)
    assert (counts == 2).all()
    directed = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    assert len(np.unique(directed, axis=0)) == len(directed)  # no edge walked twice the same way
    p = walk_body.positions.astype(np.float64)[f]
    assert np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6 > 0


def bent_frames(clip, body):
    """The frames of each side's most bent knee and elbow."""
    pos = clip.fk().positions
    out = set()
    for s in ("left", "right"):
        for a, b, c in (("hip", "knee", "ankle"), ("shoulder", "elbow", "wrist")):
            u = pos[:, body.joint(f"{s}_{a}")] - pos[:, body.joint(f"{s}_{b}")]
            v = pos[:, body.joint(f"{s}_{c}")] - pos[:, body.joint(f"{s}_{b}")]
            out.add(int(np.argmin((u * v).sum(1) / np.linalg.norm(u, axis=1) / np.linalg.norm(v, axis=1) * -1)))
    return sorted(out)


CRACK_CLIPS = {"walk": sample_path(), "bandai kick": SHARED / "bandai1_kick_normal_001.bvh",
               "bandai punch": SHARED / "bandai1_punch_normal_001.bvh"}


@pytest.mark.parametrize("name", CRACK_CLIPS)
def test_no_cracks_at_the_most_bent_knees_and_elbows(name):
    """At each frame of a clip's most bent knees and elbows (the walk's 76 degrees, Bandai's
    kick's 102 and punch's 140): no edge of the surface stretches to more than 2.5 times its
    length in the bind pose (a tear stretches the edges across it without bound; the largest are
    1.5 at the elbows and knees, 2.3 at Bandai's neck when the kicker throws his head back), and
    every point of every bone lies inside the body (no bone pokes out through a gap between
    parts). Fingers are not bones here: a hand is a mitten moved by the wrist alone."""
    path = CRACK_CLIPS[name]
    if not path.exists():
        pytest.skip("needs the Bandai clips of ../shared")
    clip = load_quiet(path)
    body = humanoid(clip.skeleton)
    mesh = clip_body(clip, 5480)
    e = edges(mesh.indices)
    rest = np.linalg.norm(np.diff(mesh.positions.astype(np.float64)[e], axis=1)[:, 0], axis=1)
    parents = clip.skeleton.parents
    pose = clip.fk(np.array(bent_frames(clip, body)))
    spans = np.linalg.norm(clip.fk().positions - clip.fk().positions[:, np.maximum(parents, 0)], axis=2)
    hands = [j for s in ("left", "right") for j in range(len(parents)) if body.joint(f"{s}_wrist") in ancestors(parents, parents[j])]
    bones = np.flatnonzero((parents >= 0) & (np.ptp(spans, axis=0) < 1e-6 * spans.max()) & (spans[0] > 0))
    bones = np.setdiff1d(bones, hands)
    t = np.linspace(0.0, 1.0, 6)
    for k in range(len(pose.positions)):
        p = posed(mesh, pose.positions[k], pose.rotations[k])
        stretch = np.linalg.norm(np.diff(p[e], axis=1)[:, 0], axis=1) / np.maximum(rest, 1e-12)
        assert stretch.max() < 2.5, (k, stretch.max())
        a, b = pose.positions[k][parents[bones]], pose.positions[k][bones]
        samples = (a[:, None] + t[None, :, None] * (b - a)[:, None]).reshape(-1, 3)
        inside = winding(samples, p, mesh.indices) > 0.5
        assert inside.all(), sorted({clip.skeleton.names[j] for j in np.repeat(bones, len(t))[~inside]})


@needs_gl
def test_a_render_shows_the_head_hands_feet_and_a_broad_torso(walk):
    """Seen from the front at frame 300, the pixels at the head's middle, each hand's palm and
    each foot's instep are skin; the torso is broad and the head round, not sticks: the skin
    across the chest spans a seventh of the body's height in the picture, across the head a
    fifteenth."""
    from mocap.viewer.clip import render_clip

    body = humanoid(walk.skeleton)
    frame = np.array([300])
    pose = walk.fk(frame)
    P = pose.positions[0]
    centre = (P.min(0) + P.max(0)) / 2
    height = np.ptp(P[:, 1])
    camera = {"eye": (centre + np.array([0.25, 0.1, 1.0]) * 2.2 * height).tolist(), "target": centre.tolist(), "fov_deg": 40.0}
    (image,), _, (cam,), renderer = render_clip(walk, frame, (480, 640), 12000, camera=camera)
    image = image.astype(int)
    skin = (image[..., 0] > image[..., 1]) & (image[..., 1] > image[..., 2]) & (image[..., 0] - image[..., 2] > 30)
    at = lambda p: np.round(cam.project(np.atleast_2d(p), renderer.size, renderer.depth)[0]).astype(int)  # noqa: E731
    up = np.array([0.0, 1.0, 0.0])
    points = {"head": P[body.joint("head")] + 0.04 * height * up}
    for s in ("left", "right"):
        wrist, elbow = P[body.joint(f"{s}_wrist")], P[body.joint(f"{s}_elbow")]
        points[f"{s} hand"] = wrist + 0.045 * height * (wrist - elbow) / np.linalg.norm(wrist - elbow)
        points[f"{s} foot"] = (P[body.joint(f"{s}_ankle")] + P[body.joint(f"{s}_toe")]) / 2
    for name, p in points.items():
        x, y = at(p)
        assert skin[y - 1:y + 2, x - 1:x + 2].all(), name
    rows = np.flatnonzero(skin[30:].any(1)) + 30
    tall = rows.max() - rows.min()

    def across(p):
        x, y = at(p)
        run = skin[y]
        lo, hi = x, x
        while lo > 0 and run[lo - 1]:
            lo -= 1
        while hi < len(run) - 1 and run[hi + 1]:
            hi += 1
        return hi - lo + 1

    chest = P[body.joint("chest")] - 0.03 * height * up
    assert across(chest) > tall / 7 and across(points["head"]) > tall / 15, (across(chest), across(points["head"]), tall)
