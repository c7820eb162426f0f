"""Bodies that keep out of themselves and of the scene's boxes.

Limb segments are capsules of the body's own proportions. A thigh's or a shin's radius is
``LEG_RADIUS`` of its bone's length. The torso is the capsule about the line from the pelvis to
the middle of the shoulders, ``TORSO_RADIUS`` of the leg in radius (the joints' spacing across
the shoulders or the hips differs too much between skeletons to measure it by); an arm meets it
as its forearm's line (the elbow to the wrist). A foot meets a box as its bone lines (knee,
ankle, toe, the toe's End Site) and the sole under its ankle (``foot_lines``). Nothing is kept
further apart than the capture has it: the legs no nearer than ``LEGS_KEPT`` of the capture's
closest in the clip, an arm no nearer the torso than the capture in the same frame. A box is
solid for the whole clip: a foot keeps out of it where the capture walks through it too.

In the edit (``mocap.edit.solve``): a foot's ankle target is moved so that the foot, keeping its
orientation, stays out of the boxes (``box_targets``); once the legs are solved, a shin or foot
still more than ``BOX_SLACK`` inside a box is moved out (``clear_legs``), each run of frames over
the top where the capture stands there (the foot stands on the box, held where it lands), else
through the face that needs the least motion over it, never down, eased in and off at most
``PUSH_SPEED`` (``_out_of_boxes``); then a leg whose thigh or shin comes nearer the other leg than
their capsules allow
(the one less held on the ground) has its knee swivelled about the hip-ankle line, or its ankle
brought back towards the capture, by ``mocap.edit.limits.within_limits``. An arm keeps out of
the torso by the same means, its elbow swivelled about the shoulder-wrist line: as its hand's
reach is solved (``torso_keep_out``), and wherever the trunk's lean brought the torso onto an
arm (``clear_arms``); a hand's own targets keep out of it by the hand's length where its arm swings
round the shoulder to a goal out of reach, and where ``clear_arms`` re-solves it (``torso_targets``).
``report`` measures what a viewer sees on the written motion.
"""

from functools import cached_property, lru_cache

import numpy as np
from scipy.ndimage import binary_dilation, gaussian_filter1d, grey_dilation

from mocap.edit.contacts import spans
from mocap.edit.pose import consecutive
from mocap.edit.tasks import FEET, HANDS, smooth_up, smootherstep
from mocap.kernels import collide as kernels, measures
from mocap.rotations import quat_rotate

LEG_RADIUS = 0.12  # of a thigh's or shin's length: its capsule's radius (a calf of 5 cm on a 42 cm shin)
LEGS_KEPT = 0.9  # of the capture's closest: how near the legs may come where the capture brings them inside their capsules
TORSO_RADIUS = 0.12  # of the leg: the torso capsule's radius (10 cm on an 80 cm leg)
BOX_SLACK = 0.005  # of the leg: a foot or shin this little in a box is left there
STEP_UP = 0.5  # of the leg: the highest over a standing foot a box's top may be for the foot to stand on it
CLEAR_S = 0.1  # seconds: a push or a turn starts and ends this far around the frames that need it
PUSH_SPEED = 2.0  # leg lengths per second: the fastest a push out of a box grows or eases off
EASE_SLOPE = 1.875  # ``smootherstep``'s steepest slope: a push eased in over n frames moves at most this x its peak / n a frame
SKIRT = 3.0  # a push lifts a foot beside a box at most to a skirt this steep around its face (rise over run)
ROUND_S = 0.03  # seconds: a push's start and end rounded over about this (``smooth_up``: no jolt)
LANDING = 0.05  # of the leg: a foot coming down onto a box's top slows over about this
SAMPLES = 4  # points a segment of a foot's lines is sampled at for the skirt
PASSES = 8  # pushes out of boxes, each from where the one before left the leg (which falls short: off a 0.4-leg box, 4-8)
SAME = 1e-6  # of the leg: an arm this much nearer the torso than the capture is where the capture has it (rounding)
TORSO_SOFT = 0.05  # of the leg: a hand's target this far beyond its room from the torso is not moved (``torso_targets``)
TORSO_SMOOTH_S = 0.1  # seconds: how a push of a hand's targets out of the torso is smoothed over frames
REPORT_DEPTH = 0.01  # of the leg: the report's deepest allowed point of a shin or foot in a box
REPORT_SHINS = 0.5  # of the capture's closest: the report's closest allowed shins


def _rows(a):
    return np.ascontiguousarray(a, np.float64)


def gaps(first, pairs, second=None):
    """(N, P) the closest distances between pairs (P, 4) of segments: columns ``pairs[k, :2]`` of
    ``first`` (N, A, 3) against ``pairs[k, 2:]`` of ``second`` (N, B, 3; default ``first``); a
    column twice is a point (``kernels.collide.segment_gaps``)."""
    first = _rows(first)
    out = np.empty((len(first), len(pairs)))
    kernels.segment_gaps(out, first, first if second is None else _rows(second), np.asarray(pairs, np.int64).reshape(-1, 4))
    return out


def leg_joints(body, foot):
    """(hip, knee, ankle) joints of a foot's leg."""
    side = foot.split("_")[0]
    return tuple(body.joint(f"{side}_{r}") for r in ("hip", "knee", "ankle"))


def foot_chain(body, foot):
    """(K,) the joints a foot meets boxes with: knee, ankle, then down its first children to an End Site."""
    sk = body.skeleton
    chain = list(leg_joints(body, foot)[1:])
    toe = body.joints.get(f"{foot.split('_')[0]}_toe")
    if toe is not None:
        chain.append(toe)
    while len(sk.children(chain[-1])):
        chain.append(int(sk.children(chain[-1])[0]))
    return np.array(chain)


def foot_lines(s, foot, positions, rotations):
    """(F, K + 2, 3) the polyline a foot meets boxes with in ``positions`` (F, J, 3) and
    ``rotations`` (F, J, 4): its ``foot_chain``, then the sole under the ankle (the ankle's rest
    height straight below it in the rest pose, fixed to the foot: the heel) and back to the ankle,
    so the heel keeps out as the toes do."""
    chain = foot_chain(s.body, foot)
    ankle = int(chain[1])
    rest = np.broadcast_to(-s.soles[0][foot][0] * s.up.vector, positions[:, ankle].shape)
    sole = positions[:, ankle] + quat_rotate(rotations[:, ankle], rest)
    return np.concatenate([positions[:, chain], sole[:, None], positions[:, ankle, None]], axis=1)


def leg_pairs(mine, theirs):
    """(4, 4) ``gaps``' pairs of one leg's thigh and shin (``mine``: hip, knee, ankle columns)
    against the other's (``theirs``): thigh-thigh, thigh-shin, shin-thigh, shin-shin."""
    return np.array([[*mine[i:i + 2], *theirs[k:k + 2]] for i in range(2) for k in range(2)])


def leg_capsules(body, positions):
    """(4,) the sums of the two capsules' radii for ``leg_pairs`` (left against right), from the
    bones in frame 0 of ``positions`` (F, J, 3)."""
    left, right = LEG_RADIUS * np.linalg.norm(np.diff(positions[0, [leg_joints(body, f) for f in FEET]], axis=1), axis=2)
    return (left[:, None] + right[None, :]).ravel()


@lru_cache(maxsize=32)
def arm_joints(body, hand):
    """(shoulder, elbow, wrist) joints of a hand's arm (worked out once a body)."""
    side = hand.split("_")[0]
    return tuple(body.joint(f"{side}_{r}") for r in ("shoulder", "elbow", "wrist"))


def torso_line(body, positions):
    """(N, 2, 3) the torso's line in ``positions`` (N, J, 3): from the pelvis to the middle of the shoulders."""
    mid = 0.5 * (positions[:, body.joint("left_shoulder")] + positions[:, body.joint("right_shoulder")])
    return np.stack([positions[:, body.joint("pelvis")], mid], axis=1)


def arm_clearance(positions, arm, torso):
    """(N,) how near an arm's forearm (elbow to wrist: columns ``arm[1:]`` of ``positions``
    (N, J, 3); ``arm`` shoulder, elbow, wrist) comes to the ``torso_line`` (N, 2, 3)."""
    return gaps(positions, [[arm[1], arm[2], 0, 1]], torso)[:, 0]


class Clearances:
    """How near the capture (``positions`` (F, J, 3) of ``body``; ``skip`` frames of a reference
    pose first) brings its limbs to each other and to its torso, each measured where first asked
    (the solver's steps and the report share them): ``legs`` (F, 4) the gaps of ``leg_pairs``
    (left against right), ``closest_legs`` (4,) their least after ``skip``, ``torso`` (F, 2, 3)
    the ``torso_line``, ``arm(hand)`` (F,) the ``arm_clearance`` of a hand's arm from it (``arms``:
    both)."""

    def __init__(self, body, positions, skip):
        self.body, self.positions, self.skip = body, positions, skip

    @cached_property
    def legs(self):
        return gaps(self.positions, leg_pairs(*(leg_joints(self.body, f) for f in FEET)))

    @cached_property
    def closest_legs(self):
        return self.legs[self.skip:].min(0, initial=np.inf)

    @cached_property
    def torso(self):
        return torso_line(self.body, self.positions)

    @cached_property
    def arms(self):
        """(2, F) the ``arm_clearance`` of each of ``HANDS``' arms, both in one pass."""
        return np.ascontiguousarray(gaps(self.positions, [[*arm_joints(self.body, hand)[1:], 0, 1] for hand in HANDS], self.torso).T)

    def arm(self, hand):
        return self.arms[HANDS.index(hand)]


def torso_keep_out(s, hand, frames):
    """For ``within_limits``: ``inside(p, columns, rows)``, (rows,) bool, the rows of ``frames``
    (N,) where the hand's arm in ``p`` comes nearer the torso's line than its capsule (or the
    capture in that frame): the torso's radius, or the capture's clearance where it is nearer, from
    its line now (solving an arm moves neither)."""
    arm = list(arm_joints(s.body, hand))
    torso = torso_line(s.body, s.pose.positions[consecutive(frames)])
    allowed = np.minimum(TORSO_RADIUS * s.leg, s.clearances.arm(hand)[frames] - SAME * s.leg)

    def inside(p, columns, rows=slice(None)):
        return arm_clearance(p, columns[arm], torso[rows]) < allowed[rows]

    return inside


def hand_points(s, hand):
    """(P,) a hand's joints: its wrist and every joint below it (fingers, End Sites)."""
    return s.body.skeleton.subtrees[arm_joints(s.body, hand)[2]].nonzero()[0]


@lru_cache(maxsize=16)
def _arms(body):
    """``(upper, arms, points, ends)`` of ``body`` for ``clear_arms`` (worked out once a body): the
    joints above the pelvis and the wrists (``Skeleton.with_ancestors``), ``HANDS``' (shoulder,
    elbow, wrist) (2, 3), their hands' joints (``hand_points``) one after the other and where
    each hand's end (3,) (0 first)."""
    points = [body.skeleton.subtrees[arm_joints(body, hand)[2]].nonzero()[0] for hand in HANDS]
    return (body.skeleton.with_ancestors([body.joint("pelvis"), *(arm_joints(body, hand)[2] for hand in HANDS)]),
            np.array([arm_joints(body, hand) for hand in HANDS], np.int64), np.concatenate(points),
            np.cumsum([0] + [p.size for p in points]))


def _line_gaps(points, torso):
    """``(gap (N,), away (N, 3))``: how far ``points`` (N, 3) are from the torso's line ``torso``
    (N, 2, 3), and the unit direction from its nearest point to them."""
    a, b = torso[:, 0], torso[:, 1]
    axis = b - a
    t = np.clip(np.einsum("ni,ni->n", points - a, axis) / np.maximum(np.einsum("ni,ni->n", axis, axis), 1e-300), 0.0, 1.0)
    off = points - (a + t[:, None] * axis)
    gap = np.linalg.norm(off, axis=-1)
    return gap, off / np.maximum(gap, 1e-300)[:, None]


def torso_targets(s, hand, frames, targets):
    """(N, 3) a hand's wrist ``targets`` (N, 3) at ``frames`` (N,) moved straight out from the
    torso's line of the working pose so that none comes nearer it than the torso's radius and the
    hand's length (``hand_points``, in the first frame: the whole hand out of the torso whichever
    way it points), or than the capture's wrist there where nearer, softly: a target that far or
    farther is not moved, one up to ``TORSO_SOFT`` of the leg nearer is moved out by a share that
    grows smoothly (C1) from none, and none ends nearer than that room less half of it; the push
    smoothed over ``TORSO_SMOOTH_S``. A goal the body walks into, or a way across the front of
    the chest, then goes round the torso, reaching less (the report measures the hand against
    the goal)."""
    at = consecutive(frames)
    torso = torso_line(s.body, s.pose.positions[at])
    wrist, rest = arm_joints(s.body, hand)[2], s.pose.source.positions[0]
    length = float(np.linalg.norm(rest[hand_points(s, hand)] - rest[wrist], axis=-1).max())
    soft = TORSO_SOFT * s.leg
    own = _line_gaps(s.pose.source.positions[at, wrist], s.clearances.torso[frames])[0]
    room = np.minimum(TORSO_RADIUS * s.leg + length + 0.5 * soft, own - SAME * s.leg)

    def pushed(p):
        gap, away = _line_gaps(p, torso)
        x = np.clip((gap - room) / soft, -1.0, 0.0)
        return p + (np.maximum(room + soft * (x + 0.5 * x * x) - gap, 0.0) * (gap < room))[:, None] * away

    first = pushed(targets) - targets
    if not first.any():
        return targets
    if not isinstance(at, slice) and (np.diff(frames) != 1).any():
        return targets + first  # (not one run of frames: left unsmoothed)
    return pushed(targets + gaussian_filter1d(first, max(1.0, TORSO_SMOOTH_S / s.pose.frame_time), axis=0, mode="constant"))


def clear_arms(s, solve):
    """Arms the trunk's lean (or anything else) put into the torso, re-solved where their hands are
    (``torso_targets``: out of it), their elbows swivelled out (``solve(hand, frames, targets)``;
    see ``torso_keep_out``). Inside: the forearm nearer the torso's line than its radius or the
    capture's clearance, or the hand's nearest point nearer than its radius or the capture's
    (``kernels.collide.arms_inside``, both hands in one pass)."""
    pose, body = s.pose, s.body
    upper, arms, points, ends = _arms(body)
    at = pose.turned[:, upper].any(1).nonzero()[0]  # (elsewhere the arms and the torso are as the capture has
    # them, carried at most: no nearer each other than it)
    if not at.size:
        return
    inside = np.empty((len(HANDS), at.size), bool)
    kernels.arms_inside(inside, pose.positions, pose.source.positions, at, points, ends, arms, s.clearances.arms,
                        body.joint("pelvis"), body.joint("left_shoulder"), body.joint("right_shoulder"), TORSO_RADIUS * s.leg,
                        SAME * s.leg)
    if not inside.any():
        return
    pad = _pad(pose.frame_time)
    for hand, near, arm in zip(HANDS, inside, arms.tolist()):
        if near.any():
            frames = np.zeros(pose.n_frames, bool)
            frames[at[near]] = True
            frames = np.flatnonzero(binary_dilation(frames, iterations=pad))
            solve(hand, frames, torso_targets(s, hand, frames, pose.positions[frames, arm[2]]))


def _pad(frame_time):
    """Frames re-solved on either side of those inside: ``CLEAR_S`` and the reach of
    ``within_limits``' smoothing (``smooth_up``: 4 of its widths, at least a frame each), so that
    a turn eases in and out within them."""
    return int(round(CLEAR_S / frame_time)) + 4 * int(np.ceil(max(1.0, 0.05 / frame_time)))


def _held(s, foot):
    """(F,) how much a foot is held on the ground (its plan's weight; 0 where none plants it)."""
    plan = s.feet.get(foot)
    return np.zeros(s.pose.n_frames) if plan is None else plan.weight


def box_depth(lines, box):
    """``(depth (N,), need (N, 6))`` of the polylines ``lines`` (N, K, 3) in ``box``: ``kernels.collide.chain_box``."""
    depth, need = np.empty(len(lines)), np.empty((len(lines), 6))
    kernels.chain_box(depth, need, _rows(lines), np.asarray(box.lo, np.float64), np.asarray(box.hi, np.float64))
    return depth, need


def _out_of_boxes(s, lines, captured, standing):
    """(F, 3) how far to move the polylines ``lines`` (F, K, 3) so that none goes more than
    ``BOX_SLACK`` into a box, in every frame (a box is solid for the whole clip, where the capture
    walks through it too): per run of frames, over the top where the foot stands in it
    (``standing`` (F,) bool, the capture's contacts: it stands on the box, held where it lands)
    and the top is at most ``STEP_UP`` over it, else through the face needing the least motion
    over the run (never down: the floor is there), aiming ``BOX_SLACK`` past it. Each push grows from none ahead of the frames
    that need it and eases off after at most ``PUSH_SPEED`` (``_slowed``), rounded over
    ``ROUND_S``; beside a box it lifts the lines no further than a skirt ``SKIRT`` steep around
    the face needs, and it never takes them much further than past the face's plane (a smooth
    maximum over ``LANDING``: a foot the edit already lifts over the top is not lifted again, one
    coming down onto it slows there). Where the foot stands outside the boxes as the capture has
    it (``lines`` are ``captured`` (F, K, 3)), nothing moves it, the pushes eased off towards those
    frames (``_ease_edges``). None where nothing needs moving."""
    up, ft = s.up, s.pose.frame_time
    down = 2 * up.axis + (0 if up.sign > 0 else 1)  # ``need``'s columns for moving down and up
    top = 2 * up.axis + (1 if up.sign > 0 else 0)
    rate = PUSH_SPEED * s.leg * ft
    push, inside = np.zeros((len(lines), 6)), np.zeros(len(lines), bool)
    for box in s.obstacles:
        depth, need = box_depth(lines, box)
        need[:, down] = np.inf
        wanted = np.zeros_like(push)
        for a, b in spans(depth > BOX_SLACK * s.leg):
            over = standing[a:b].any() and need[a:b, top].max() <= STEP_UP * s.leg
            k = top if over else int(np.argmin(need[a:b].sum(0)))
            wanted[a:b, k] = np.maximum(wanted[a:b, k], need[a:b, k] + BOX_SLACK * s.leg)
        if not wanted.any():
            continue
        inside |= depth > BOX_SLACK * s.leg
        faces = wanted.max(0) > 0  # (the faces pushed through only)
        eased = np.minimum(_slowed(wanted, rate), _slowed(_past_faces(lines, box, SKIRT) * faces, rate))
        eased = np.stack([smooth_up(c, ft, ROUND_S) for c in eased.T], axis=1)
        room = _past_faces(lines, box, 0.0, signed=True) + BOX_SLACK * s.leg
        push = np.maximum(push, np.minimum(eased, 0.5 * (room + np.sqrt(room * room + (LANDING * s.leg) ** 2))))
    still = standing & ~inside & (np.abs(lines - captured).max((1, 2)) <= 1e-9 * s.leg)
    push[still] = 0.0
    _ease_edges(push, np.flatnonzero(~still), rate)
    return push[:, 1::2] - push[:, 0::2] if push.any() else None


def _past_faces(lines, box, skirt, signed=False):
    """(F, 6) how far the polylines ``lines`` (F, K, 3) (sampled ``SAMPLES`` a segment) move along
    -x, +x, -y, +y, -z, +z to lie wholly past the plane of the box's face that way, a point
    beside the face (by d across it) only as far as ``SKIRT`` d under that plane (0 where they
    do): no more lift than a box with sloped skirts needs, so that a foot beside a box is not lifted."""
    lo, hi = np.asarray(box.lo, np.float64), np.asarray(box.hi, np.float64)
    t = np.linspace(0.0, 1.0, SAMPLES + 1)[:-1, None]
    points = np.concatenate([(lines[:, :-1, None] + t * np.diff(lines, axis=1)[:, :, None]).reshape(len(lines), -1, 3),
                             lines[:, -1:]], axis=1)  # (F, P, 3)
    beside = np.maximum(np.maximum(lo - points, points - hi), 0.0) ** 2  # (F, P, 3) how far outside each slab
    out = np.empty((len(lines), 6))
    for a in range(3):
        under = skirt * np.sqrt(beside.sum(-1) - beside[..., a])  # (F, P) across the face's rectangle
        out[:, 2 * a] = (points[..., a] - lo[a] - under).max(1)
        out[:, 2 * a + 1] = (hi[a] - points[..., a] - under).max(1)
    return out if signed else np.maximum(out, 0.0)


def _slowed(push, rate):
    """(F, 6) the least profile over ``push`` (F, 6) >= 0 that changes at most ``rate`` a frame
    (its dilation by a cone)."""
    reach = int(np.ceil(push.max(initial=0.0) / rate))
    cone = -rate * np.abs(np.arange(-reach, reach + 1, dtype=np.float64))
    return grey_dilation(push, structure=cone[:, None], mode="nearest")


def _ease_edges(kept, moved, rate):
    """Ease the pushes ``kept`` (F, 6) in place from none at the edges of the runs of ``moved``
    frames (N,) along ``smootherstep`` (no faster than ``rate`` a frame), so a push starts without
    a jolt (its linear ramp at full speed jerked the leg in the run's first frame)."""
    mask = np.zeros(len(kept), bool)
    mask[moved] = True
    for a, b in spans(mask):
        peak = kept[a:b].max(0)  # (6,)
        n = np.ceil(EASE_SLOPE * peak / rate)[None]
        i = np.arange(b - a, dtype=np.float64)[:, None]
        env = np.broadcast_to(peak, (b - a, 6))
        if a > 0:
            env = np.minimum(env, peak * smootherstep((i + 1) / (n + 1)))
        if b < len(kept):
            env = np.minimum(env, peak * smootherstep((b - a - i) / (n + 1)))
        kept[a:b] = np.minimum(kept[a:b], env)


def box_targets(s, foot, targets):
    """(F, 3) a foot's ankle ``targets`` (F, 3) moved so that the foot, keeping its orientation
    there, stays out of the boxes (before its leg is solved: the shin waits for ``clear_legs``)."""
    if not s.obstacles:
        return targets
    pose = s.pose
    p = foot_lines(s, foot, pose.positions, pose.rotations)[:, 1:]
    src = foot_lines(s, foot, pose.source.positions, pose.source.rotations)[:, 1:]
    shift = _out_of_boxes(s, targets[:, None] + (p - p[:, :1]), src, s.standing(foot))
    return targets if shift is None else targets + shift


def clear_legs(s, solve):
    """Feet and shins out of the boxes, then the legs out of each other (see the module's doc),
    once the legs are solved. ``solve(foot, frames, targets, keep_out=None)`` re-solves a leg
    onto ankle ``targets`` (N, 3) at ``frames``."""
    for foot in FEET if s.obstacles else ():
        pose, ankle, standing = s.pose, foot_chain(s.body, foot)[1], s.standing(foot)
        captured = foot_lines(s, foot, pose.source.positions, pose.source.rotations)
        for _ in range(PASSES):
            shift = _out_of_boxes(s, foot_lines(s, foot, pose.positions, pose.rotations), captured, standing)
            if shift is None:
                break
            frames = np.flatnonzero(np.abs(shift).max(1) > 0)
            solve(foot, frames, pose.positions[frames, ankle] + shift[frames])
    _apart(s, solve)


def _apart(s, solve):
    pose = s.pose
    legs = [leg_joints(s.body, f) for f in FEET]
    allowed = np.minimum(leg_capsules(s.body, pose.source.positions), LEGS_KEPT * s.clearances.closest_legs)
    pad = _pad(pose.frame_time)
    pairs = leg_pairs(*legs)
    now = None  # the legs' gaps in the working pose, measured again after a leg moves
    for (foot, other), (mine, theirs) in zip((FEET, FEET[::-1]), (legs, legs[::-1])):
        now = gaps(pose.positions, pairs) if now is None else now
        close = (now < allowed).any(1) & (_held(s, foot) <= _held(s, other))
        if not close.any():
            continue
        frames = np.flatnonzero(binary_dilation(close, iterations=pad))
        fixed = pose.positions[:, theirs][frames]  # (N, 3, 3) the other leg, as it stays
        order = [0, 1, 2, 3] if foot == FEET[0] else [0, 2, 1, 3]  # the left-right pairs as (this bone, that bone)

        def near(p, columns, rows=slice(None), mine=mine, fixed=fixed, order=order):
            return (gaps(p, leg_pairs(columns[list(mine)], (0, 1, 2)), fixed[rows]) < allowed[order]).any(1)

        solve(foot, frames, pose.positions[frames, mine[2]], near)
        now = None


def report(s, pos, rot):
    """``(entry, unmet)``: where the written motion's positions ``pos`` (F, J, 3) (``rot`` (F, J,
    4) its world rotations) go into boxes (wherever they do: the capture walking through a box
    excuses nothing, the box is there), bring the shins together or an arm into the torso beyond
    what the capture does, each with
    its ``windows`` (``[start, stop)`` runs; keyed ``boxes`` (a box's shins and feet, and its
    ``arm_max_depth`` and ``arm_windows``: the arms, shoulder to wrist), ``shins``, ``left_arm_torso``,
    ``right_arm_torso``) and the lines ``report["unmet"]`` gets for them."""
    body, leg = s.body, s.leg
    entry, unmet = {"boxes": {}}, []
    for box in s.obstacles:  # (solid for the whole clip: where the capture walks through it too)
        depth = np.max([box_depth(foot_lines(s, f, pos, rot), box)[0] for f in FEET], axis=0)
        deep = spans(depth > REPORT_DEPTH * leg).tolist()
        entry["boxes"][box.name] = {"max_depth": float(depth.max(initial=0.0) / leg), "windows": deep}
        if deep:
            unmet.append(f"a shin or foot goes {depth.max() / leg:.1%} of the leg into box {box.name!r} (frames {deep})")
        arm = np.max([box_depth(pos[:, list(arm_joints(body, hand))], box)[0] for hand in HANDS], axis=0)
        deep = spans(arm > REPORT_DEPTH * leg).tolist()
        entry["boxes"][box.name].update(arm_max_depth=float(arm.max(initial=0.0) / leg), arm_windows=deep)
        if deep:
            unmet.append(f"an upper arm or forearm goes {arm.max() / leg:.1%} of the leg into box {box.name!r} (frames {deep})")
    (_, lk, la), (_, rk, ra) = (leg_joints(body, f) for f in FEET)
    arms = [arm_joints(body, hand) for hand in HANDS]
    first, n = s.clearances.skip, len(pos)
    shins, forearms, torso = np.empty((n, 1)), np.empty((n, len(HANDS))), np.empty((n, 2, 3))
    kernels.segment_gaps(shins, pos, pos, np.array([[lk, la, rk, ra]], np.int64))
    shins = shins[:, 0]
    closest = float(s.clearances.closest_legs[3])  # (``leg_pairs``' last: shin against shin)
    crossed = spans(shins < REPORT_SHINS * closest).tolist()
    entry["shins"] = {"closest": float(shins[first:].min(initial=np.inf) / leg), "source_closest": closest / leg, "windows": crossed}
    if crossed:
        unmet.append(f"the shins come {shins.min() / leg:.3f} leg apart, the capture's closest is {closest / leg:.3f} (frames {crossed})")
    radius = TORSO_RADIUS * leg
    measures.torso_line(torso, pos, body.joint("pelvis"), body.joint("left_shoulder"), body.joint("right_shoulder"))  # (``torso_line``'s)
    kernels.segment_gaps(forearms, pos, torso, np.array([[*arm[1:], 0, 1] for arm in arms], np.int64))  # (``arm_clearance``)
    for near, hand, least in zip(forearms.T, HANDS, (forearms.min(0) / leg).tolist()):
        inside = spans((near < radius) & (near < s.clearances.arm(hand) - SAME * leg)).tolist()
        entry[f"{hand.split('_')[0]}_arm_torso"] = {"closest": least, "radius": radius / leg, "windows": inside}
        if inside:
            unmet.append(f"the {hand.replace('_', ' ')} or its elbow goes into the torso (frames {inside})")
    return entry, unmet
