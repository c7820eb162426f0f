"""Smoothing a clip: jitter filtered out of every joint's rotation, on the quaternion sphere, and
out of its position channels (the root's path) by a zero-phase low-pass filter (a Butterworth run
forward and backward) or, as an option, the one-euro filter; then each foot the filter made skate
put back where the clip had it down, as it was (its ankle's place and its orientation, the leg
turned onto it in closed form).

A rotation is filtered as a unit quaternion, never as Euler angles: the joint's quaternions are
made sign-continuous (``mocap.rotations.hemisphere``), a running reference on the sphere is the
filtered quaternions renormalised, and the filter then runs on each frame's offset from that
reference in its tangent space (the rotation vector of ``ref^-1 q``, a few degrees at most),
mapped back by the exponential. A reference pose in frame 0 (``mocap.edit.pose.reference_pose``)
is not motion: it stays as it is and the filter runs over the frames after it.
"""

from dataclasses import replace

import numpy as np

DEFAULT_CUTOFF = 6.0  # Hz: the usual low-pass of gait kinematics (Winter, Biomechanics and Motor Control of Human Movement, 2009)
CYCLE_FRAMES = 5.0  # ... at most a fifth of the frame rate, so that a low rate is filtered well inside its Nyquist band
ORDER = 4  # of the Butterworth; run forward and backward, its gain squared with no lag (a 2nd order let 0.5 deg noise through
# at 120 fps: the jitter of smooth captures (Xia's) came back 2.3x theirs)
PAD_CYCLES = 2.0  # periods of the cutoff the ends are padded by (odd reflection: a straight line passes unchanged)
LOWEST = 1e-5  # of the Nyquist frequency: the lowest cutoff (scipy's Butterworth design is singular by 1e-9 of it)
METHODS = ("butterworth", "one-euro")
ONE_EURO_BETA = 1.0  # Hz of cutoff the one-euro filter adds per radian a second, or per body size a second (positions)
ONE_EURO_D_CUTOFF = 1.0  # Hz: the cutoff of its speed estimate (Casiez, Roussel and Vogel's default)
REPLANT = 1.2  # a foot whose pivot skate the filter raised past this many times the source's is planted again


def default_cutoff(frame_time):
    """Hz: ``DEFAULT_CUTOFF``, at most a ``CYCLE_FRAMES``-th of the frame rate (4 Hz at 20 fps)."""
    return min(DEFAULT_CUTOFF, 1.0 / (CYCLE_FRAMES * frame_time))


def lowpass(x, frame_time, cutoff, method="butterworth", scale=1.0):
    """``x`` (F, ...) low-passed along its frames at ``cutoff`` Hz (frame_time: seconds).
    butterworth: ``ORDER``-th order, forward and backward (``scipy.signal.sosfiltfilt``: no lag,
    the gain squared, -6 dB at the cutoff), the ends padded by odd reflection over ``PAD_CYCLES``
    periods of the cutoff; one-euro: ``mocap.kernels.filters.one_euro`` with the cutoff its
    least, its speed measured in units of ``scale`` (causal: it lags where it smooths)."""
    from scipy import signal

    from mocap.kernels.filters import one_euro

    x = np.asarray(x, np.float64)
    n = len(x)
    if n < 2:
        return x.copy()
    flat = x.reshape(n, -1)
    if method == "butterworth":
        sos = signal.butter(ORDER, cutoff, fs=1.0 / frame_time, output="sos")
        pad = min(n - 1, int(round(PAD_CYCLES / (cutoff * frame_time))))
        # filtered about the line through the ends: a cutoff whose period outlasts the padding keeps the line, not the start
        line = flat[:1] + (flat[-1:] - flat[:1]) * np.linspace(0.0, 1.0, n)[:, None]
        out = signal.sosfiltfilt(sos, flat - line, axis=0, padlen=pad) + line
    else:
        out = np.empty_like(flat)
        one_euro(out, np.ascontiguousarray(flat / scale), frame_time, cutoff, ONE_EURO_BETA, ONE_EURO_D_CUTOFF)
        out *= scale
    return out.reshape(x.shape)


def smooth_rotations(quats, frame_time, cutoff, method="butterworth"):
    """(F, K, 4) unit quaternions ``(w, x, y, z)`` low-passed on the sphere (see the module's
    docstring): the reference the quaternions filtered and renormalised, each frame's tangent
    offset from it filtered and mapped back."""
    from scipy.spatial.transform import Rotation

    from mocap.rotations import hemisphere, quat_conj, quat_mul

    q = hemisphere(quats)
    ref = lowpass(q, frame_time, cutoff, method)
    ref /= np.linalg.norm(ref, axis=-1, keepdims=True)
    offset = Rotation.from_quat(quat_mul(quat_conj(ref), q).reshape(-1, 4), scalar_first=True).as_rotvec()
    offset = lowpass(offset.reshape(q.shape[:-1] + (3,)), frame_time, cutoff, method)
    turn = Rotation.from_rotvec(offset.reshape(-1, 3)).as_quat(scalar_first=True).reshape(q.shape)
    return quat_mul(ref, turn)


def check_options(cutoff, method, frame_time):
    """``ValueError`` unless ``method`` is one of ``METHODS`` and ``cutoff`` (Hz; None: the
    default) lies from ``LOWEST`` of the Nyquist frequency (half the frame rate) up to below it."""
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}, found {method!r}")
    nyquist = 0.5 / frame_time
    if cutoff is not None and not LOWEST * nyquist <= cutoff < nyquist:
        raise ValueError(f"the cutoff must lie from {LOWEST * nyquist:.3g} Hz up to below {nyquist:g} Hz (half the frame rate, "
                         f"{1 / frame_time:g} fps), found {cutoff!r}")


def smooth(motion, *, cutoff=None, method="butterworth", mapping=None, up=None):
    """``(Motion, report)``: ``motion`` smoothed at ``cutoff`` Hz (None: ``default_cutoff``) by
    ``method`` (``METHODS``): every joint with three rotation channels on the sphere
    (``smooth_rotations``), the angles of a joint with fewer as they are (about their fixed
    axes), every position channel (the root's path) as it is; Euler angles written nearest the
    source's own (continuous). On a humanoid skeleton (``mapping``, ``up``: as
    ``mocap.edit.edit`` takes them; default detected) the contacts are detected (as
    ``mocap.edit.PlantFeet`` does) on the source's own world positions and on those low-passed
    alike, a point down where either has it down (jitter hides contacts in the source; a low
    cutoff smears a landing into the contact), and a foot whose pivot skate over them (the
    slower of heel and toe, across the ground) the filter raised past ``REPLANT`` times the
    source's is put back where the source has it over them (``_feet_put_back``): a filter run
    across a landing carries its speed into the contact. A capture that slides as much as before
    is left as filtered.

    The report: ``cutoff_hz``, ``method``, the ``window`` ``[start, stop)`` filtered, the counts of
    ``rotations`` and ``position_channels`` filtered, and ``feet`` (None where no humanoid
    mapping fits): per foot (by its role, ``left_ankle``) its ``n_contact_frames``, its pivot
    skate (units per second) in the source, filtered, and where it was ``planted`` (put back),
    after (``pivot_skate_after``)."""
    from mocap.edit import PlantFeet
    from mocap.edit.feet import foot_contacts, leg_length
    from mocap.edit.pose import reference_pose
    from mocap.edit.tasks import blend_frames
    from mocap.humanoid import EFFECTORS, humanoid
    from mocap.kernels.pose import write_nearest_euler
    from mocap.up_axis import Up, detect_up

    ft, n = motion.frame_time, motion.n_frames
    check_options(cutoff, method, ft)
    cutoff = default_cutoff(ft) if cutoff is None else float(cutoff)
    sk = motion.skeleton
    first = 1 if reference_pose(motion) else 0
    report = {"cutoff_hz": cutoff, "method": method, "window": [first, n], "rotations": 0, "position_channels": 0, "feet": None}
    if n - first < 2:
        return motion, report
    size = _size(motion)
    channels = motion.channels.copy()
    full = np.flatnonzero((sk.rot_cols >= 0).all(1))
    local = motion.local_rotations
    local[first:, full] = smooth_rotations(local[first:, full], ft, cutoff, method)
    changed = np.zeros(local.shape[:2], bool)
    changed[first:, full] = True
    write_nearest_euler(channels, local, changed, sk.rot_cols, sk.rot_axes)
    few = np.flatnonzero((sk.rot_cols >= 0).any(1) & ~(sk.rot_cols >= 0).all(1))
    partial = sk.rot_cols[few][sk.rot_cols[few] >= 0]
    channels[first:, partial] = lowpass(np.unwrap(channels[first:, partial], period=360.0, axis=0), ft, cutoff, method, 180.0 / np.pi)
    moved = sk.pos_cols[sk.pos_cols >= 0]
    channels[first:, moved] = lowpass(channels[first:, moved], ft, cutoff, method, size)
    report.update(rotations=int(full.size + few.size), position_channels=int(moved.size))
    smoothed = motion.with_channels(channels)
    try:
        body = humanoid(sk, mapping)
    except ValueError:
        return smoothed, report
    pose = motion.fk()
    source = pose.positions
    up = detect_up(body, source) if up is None else up if isinstance(up, Up) else Up.parse(up)
    quiet = source.copy()
    quiet[first:] = lowpass(source[first:], ft, cutoff, method, size)
    task = PlantFeet(start=first)
    leg = leg_length(body, source)
    filtered = smoothed.fk(only="positions").positions
    report["feet"], planting = {}, {}
    for foot in task.feet:
        contact = np.zeros(n, bool)
        for take in (source, quiet):
            contact |= np.any(foot_contacts(replace(task, reference=take), body, foot, filtered, up, leg, ft, first, n)[1], axis=0)
        skate = [_pivot_skate(p, body, foot, up, ft, contact) for p in (source, filtered)]
        report["feet"][EFFECTORS[foot]] = {"n_contact_frames": int(contact.sum()), "pivot_skate_source": skate[0],
                                           "pivot_skate_filtered": skate[1], "planted": skate[1] > REPLANT * skate[0]}
        if report["feet"][EFFECTORS[foot]]["planted"]:
            planting[foot] = contact
    if not planting:
        return smoothed, report
    planted = _feet_put_back(smoothed, motion, pose, body, planting, blend_frames(task, ft), first)
    after = planted.fk(only="positions").positions
    for foot, contact in planting.items():
        report["feet"][EFFECTORS[foot]]["pivot_skate_after"] = _pivot_skate(after, body, foot, up, ft, contact)
    return planted, report


def _pivot_skate(positions, body, foot, up, frame_time, contact):
    """Units a second: the mean over ``contact`` (F,) of the slower of ``foot``'s heel and toe
    across the ground in ``positions`` (F, J, 3) (0 without contacts)."""
    from mocap.edit.contacts import horizontal_speed
    from mocap.edit.feet import toe_joint

    if not contact.any():
        return 0.0
    points = [k for k in (body.effector(foot), toe_joint(body, foot)) if k >= 0]
    return float(np.min([horizontal_speed(positions[:, k], up, frame_time) for k in points], axis=0)[contact].mean())


def _feet_put_back(smoothed, motion, pose, body, contacts, blend, first):
    """``smoothed`` with each foot of ``contacts`` (``{foot: (F,) bool}``) put back where the
    source ``motion`` (its FK ``pose``) has it, over its contacts grown by ``blend`` frames: the
    ankle's place, the foot's world orientation and the toe's local rotation the source's, the
    leg turned onto it in closed form (``mocap.edit.limb.two_bone``, the knee on its hinge);
    eased in and out over ``blend`` frames more, the correction at the hold's edge carried on
    and faded (so the foot leaves and joins the filtered path without a jump)."""
    from scipy.ndimage import binary_dilation, distance_transform_edt, uniform_filter1d

    from mocap.edit.feet import toe_joint
    from mocap.edit.limb import hinge_axis, two_bone
    from mocap.edit.tasks import smoothstep
    from mocap.rotations import quat_conj, quat_mul, slerp

    sk = motion.skeleton
    local = smoothed.local_rotations
    source_local = motion.local_rotations
    changed = np.zeros(local.shape[:2], bool)
    for foot, contact in contacts.items():
        now = smoothed.fk()
        leg = body.path(f"{foot.split('_')[0]}_hip", body.effector(foot))
        hip, knee, ankle = leg[[0, -2, -1]]
        toe = toe_joint(body, foot)
        if len(leg) < 3 or not all((sk.rot_cols[j] >= 0).all() for j in (hip, knee, ankle)):
            continue
        place, turn = pose.positions[:, ankle], pose.rotations[:, ankle]
        bend = source_local[:, toe] if toe >= 0 and (sk.rot_cols[toe] >= 0).all() else None
        held = binary_dilation(contact, iterations=blend)
        w = smoothstep(2.0 * uniform_filter1d(held.astype(np.float64), 2 * blend + 1, mode="nearest"))
        near = distance_transform_edt(~held, return_indices=True)[1][0]  # each frame's nearest contact frame
        w[:first] = 0.0
        frames = np.flatnonzero(w > 0)
        if not frames.size:
            continue
        at, rot = now.positions[frames], now.rotations[frames]
        target = at[:, ankle] + w[frames, None] * (place[near] - now.positions[near, ankle])[frames]
        fix = quat_mul(turn[near], quat_conj(now.rotations[near, ankle]))[frames]  # the world turn onto the source's
        world_ankle = quat_mul(slerp(np.tile([1.0, 0, 0, 0], (frames.size, 1)), fix, w[frames]), rot[:, ankle])
        axis = hinge_axis(now.positions, now.rotations, (hip, knee, ankle))
        joints, limb, _ = two_bone(at, rot, sk.parents, (hip, knee, ankle), axis, target, frames)
        local[frames[:, None], joints[None]] = limb
        parent = now.rotations[frames, sk.parents[hip]] if sk.parents[hip] >= 0 else np.tile([1.0, 0, 0, 0], (frames.size, 1))
        shin = quat_mul(quat_mul(parent, limb[:, 0]), limb[:, 1])
        local[frames, ankle] = quat_mul(quat_conj(shin), world_ankle)
        changed[frames[:, None], [hip, knee, ankle]] = True
        if bend is not None:
            step = quat_mul(bend[near], quat_conj(local[near, toe]))[frames]
            local[frames, toe] = quat_mul(slerp(np.tile([1.0, 0, 0, 0], (frames.size, 1)), step, w[frames]),
                                          local[frames, toe])
            changed[frames, toe] = True
        smoothed = _written(smoothed, local, changed)
    return smoothed


def _written(motion, local, changed):
    """``motion`` with its ``changed`` (F, J) local rotations ``local`` (F, J, 4) written as the
    Euler angles nearest its own."""
    from mocap.kernels.pose import write_nearest_euler

    sk = motion.skeleton
    channels = motion.channels.copy()
    write_nearest_euler(channels, local, changed, sk.rot_cols, sk.rot_axes)
    return motion.with_channels(channels)


def _size(motion):
    """The skeleton's size: the largest extent of its rest pose (all channels 0; about the body's
    height or arm span), in its units (1 where it has none)."""
    rest = motion[:1].with_channels(np.zeros((1, motion.skeleton.n_channels))).fk(only="positions").positions[0]
    return float(np.ptp(rest, axis=0).max()) or 1.0
