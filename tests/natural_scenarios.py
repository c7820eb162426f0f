"""Issue 24's eight edits on any humanoid clip, judged on the written file.

Each scenario is built from the source clip's own body (its up axis, forward, arm and leg, as
``tests/motion_measures.py`` measures them), run with the library's public API
(``mocap.edit.edit`` with ``Reach``, ``PlantFeet``, ``LookAt`` and ``mocap.scene.Box``
obstacles), written with ``mocap.save``, read back with ``mocap.load`` and judged by
``motion_measures.acceptance`` against the source; the unedited clip is judged against itself.

Windows are centred in the clip's motion (after a T-pose frame 0) unless a centre frame is
given; on a clip shorter than a window plus two frames the window shrinks to the motion less a
frame at each end, and eases given in seconds shrink with it. "Default eases" are the library's
own; for the speed allowance they count as a third of the window (the longest the library gives
them). ``scenario(clip, name, centre, **options)`` varies one as a user would (its window, distance,
direction, eases, side, heights: ``bench/issue24_sweep.py``).

``python -m tests.natural_scenarios [CLIP...] [--json OUT] [--markdown OUT]``: the table clip x
scenario x bar (``pass`` or the failing number and frames), over every clip of ``tests/conftest
.CLIPS`` when none is named.
"""

import argparse
import json
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import motion_measures as mm  # noqa: E402

SCENARIOS = ("plant_feet", "near_reach", "far_reach_0.5s", "far_reach_1s", "look_at", "two_hands_box", "foot_over_box",
             "raised_floor")
UNEDITED = "unedited"
NEAR, FAR = 0.3, 2.5  # arm's lengths from the captured left wrist, up and out
LOOK_DEG, LOOK_LEGS = 70.0, 2.0  # the look-at target: this far left of the body's forward as the look begins, this
# many legs away
BOX_FORWARD, BOX_DOWN, BOX_GRIP, BOX_RISE = 0.5, 0.3, 0.4, 0.1  # arms before and below the shoulders; shoulder widths
# from the middle to each hand; arms the box rises over its window
STEP_HEIGHT, STEP_HALF, STEP_OUT = 0.25, 0.15, (0.35, 1.05)  # legs: the box's height, half its footprint, and how far
# out to the foot's side (the first 0.1-leg step in this range that the source's legs never enter)
RAISE = 0.15  # legs the floor is raised by
ISSUE_CASES = (  # the issue's own reports at their windows' centre frames, run besides the clip's scenarios
    ("xia-cmuskel_neutral_01_walk", "far_reach_1s", 210),  # frames [150, 270): the right knee reversed, then a snap
    ("pymo_av-8walk-meredith-hvha-rep1", "look_at", 560),  # frames [500, 620): the head flips as the body turns
)


@dataclass(frozen=True)
class Scenario:
    """An edit and how to judge it: ``tasks`` and ``obstacles`` for ``mocap.edit.edit``;
    ``floor`` asked for (None: the capture's), ``reach`` (for the speed allowance: held frames
    and ease time, None for an unreachable target or a whole-clip task), ``boxes`` ((lo, hi)),
    ``free`` (a foot's frames moved on purpose), ``note``."""

    name: str
    tasks: tuple
    obstacles: tuple = ()
    floor: float | None = None
    reach: dict | None = None
    free: dict | None = None
    note: str = ""
    boxes: tuple = field(default=())


def _up(clip):
    v = np.zeros(3)
    v[clip.up[0]] = clip.up[1]
    return v


def _shoulders(clip):
    """(F, 2, 3): the left and right shoulder joints (the elbows' parents)."""
    p = clip.parents
    return clip.positions[:, [int(p[p[clip.table[s]["wrist"]]]) for s in ("left", "right")]]


def body_axes(clip):
    """``(forward, left)`` (F, 3) unit horizontal vectors per frame: left from the right shoulder to
    the left one, forward = left x up, its sign set by where the toes point over the clip."""
    sh = _shoulders(clip)
    left = mm._unit(mm.horizontal(sh[:, 0] - sh[:, 1], clip.up))
    forward = np.cross(left, _up(clip))
    t = clip.table
    toes = sum(clip.positions[:, t[s]["toe"]] - clip.positions[:, t[s]["ankle"]] for s in ("left", "right"))
    sign = 1.0 if np.einsum("fi,fi->", forward[clip.judged], toes[clip.judged]) >= 0 else -1.0
    return sign * forward, sign * left


def arm_length(clip, side="left"):
    """Units: shoulder -> elbow -> wrist, median over frames."""
    w = clip.table[side]["wrist"]
    e = int(clip.parents[w])
    P = clip.positions
    return float(np.median(np.linalg.norm(P[:, w] - P[:, e], axis=-1) + np.linalg.norm(P[:, e] - P[:, clip.parents[e]], axis=-1)))


def window(clip, seconds, centre=None):
    """``(start, stop, shrink)``: ``seconds`` of frames about the ``centre`` frame (default the
    middle of the clip's motion), kept inside the motion; ``shrink`` < 1 where the clip is too
    short and the window is its motion less a frame at each end."""
    asked = int(round(seconds / clip.frame_time))
    first, end = clip.first + 1, len(clip.positions) - 1
    n = min(asked, end - first)
    centre = (first + end) // 2 if centre is None else int(centre)
    start = min(max(centre - n // 2, first), end - n)
    return start, start + n, n / asked


def _hold(window, ease_frames):
    a, b = window[:2]
    return a + ease_frames, b - ease_frames


def _default_reach(clip, window):
    """The speed allowance of a reachable target with default eases: a third of the window."""
    third = (window[1] - window[0]) // 3
    return dict(hold=_hold(window, third), ease_s=third * clip.frame_time)


def _given_reach(clip, window, ease_s):
    e = int(round(ease_s / clip.frame_time))
    return dict(hold=_hold(window, e), ease_s=e * clip.frame_time)


def _frames(w):
    return f"frames {w[0]}-{w[1]}" + (f" (shrunk to {w[2]:.0%} of the window: the clip is short)" if w[2] < 1 else "")


DIRECTIONS = ("up_out", "forward", "side", "up", "down", "behind")  # of a reach goal from the captured wrist: "out" and
# "side" away from the body on the hand's side, horizontally


def reach_goal(clip, window, share, side="left", direction="up_out"):
    """(3,) ``share`` arm's lengths from the captured ``side`` wrist in ``direction`` (one of
    ``DIRECTIONS``; "up_out": up and out from the shoulder at 45 degrees), mid-window."""
    mid = (window[0] + window[1]) // 2
    P = clip.positions[mid]
    w = clip.table[side]["wrist"]
    up = _up(clip)
    out = mm._unit(mm.horizontal(P[w] - P[clip.parents[clip.parents[w]]], clip.up))
    forward, left = (v[mid] for v in body_axes(clip))
    scale = share * arm_length(clip, side)
    if direction == "up_out":
        return P[w] + scale * (up + out) / np.sqrt(2.0)
    away = left if side == "left" else -left
    return P[w] + scale * {"forward": forward, "side": away, "up": up, "down": -up, "behind": -forward}[direction]


def _reach(clip, name, seconds, share, centre, ease_s=None, side="left", direction="up_out"):
    """A hand's reach; ``ease_s`` 0 is judged with the default eases' allowance (a third of the
    window, the longest the library gives eases itself; none given is no time to move in)."""
    from mocap.edit import Reach

    w = window(clip, seconds, centre)
    goal = tuple(reach_goal(clip, w, share, side, direction))
    ease_s = None if ease_s is None else ease_s * w[2]
    eases = {} if ease_s is None else dict(ease_in=ease_s, ease_out=ease_s)
    reach = _default_reach(clip, w) if not ease_s else _given_reach(clip, w, ease_s)
    reach = reach if share < 1.0 or _within_arm(clip, goal, reach["hold"], side) else None
    return Scenario(name, (Reach(f"{side}_hand", goal, *w[:2], **eases),), reach=reach,
                    note=f"{side} hand {share:g} arm {direction.replace('_', ' and ')}, {_frames(w)}, eases "
                         f"{'default' if ease_s is None else f'{ease_s:.3g} s'}")


def _within_arm(clip, goal, hold, side):
    """Whether ``goal`` (3,) lies within the arm's length of the captured ``side`` shoulder in every
    frame of ``hold`` (start, stop): a goal a hand can reach (a target 1.5 arms straight up from a
    hanging wrist is half an arm over the shoulder), judged with a reachable target's allowance."""
    shoulder = clip.parents[clip.parents[clip.table[side]["wrist"]]]
    a, b = hold
    far = np.linalg.norm(clip.positions[a:max(b, a + 1), shoulder] - np.asarray(goal), axis=-1)
    return bool(far.max() <= arm_length(clip, side))


def _look_at(clip, centre, degrees=LOOK_DEG, seconds=1.0):
    """A look ``degrees`` left of the body's forward (negative: right)."""
    from mocap.edit import LookAt

    w = window(clip, seconds, centre)
    forward, left = (v[w[0]] for v in body_axes(clip))
    a = np.radians(degrees)
    target = clip.positions[w[0], clip.table["head"]] + LOOK_LEGS * clip.leg * (np.cos(a) * forward + np.sin(a) * left)
    return Scenario("look_at", (LookAt(tuple(target), *w[:2]),), reach=_default_reach(clip, w),
                    note=f"{abs(degrees):g} deg {'left' if degrees >= 0 else 'right'} of the body's forward at head height as "
                         f"the look begins, {LOOK_LEGS:g} legs away, {_frames(w)}")


def _two_hands(clip, centre, seconds=1.0, rise=BOX_RISE):
    """Both hands on a box rising ``rise`` arms over the window, feet planted."""
    from mocap.edit import PlantFeet, Reach

    w = window(clip, seconds, centre)
    frames = np.arange(*w[:2])
    forward, left = (v[frames] for v in body_axes(clip))
    sh = _shoulders(clip)[frames]
    arm, width = arm_length(clip), float(np.median(np.linalg.norm(sh[:, 0] - sh[:, 1], axis=-1)))
    lift = rise * arm * np.linspace(0.0, 1.0, len(frames))[:, None]
    middle = sh.mean(axis=1) + arm * (BOX_FORWARD * forward - BOX_DOWN * _up(clip)) + lift * _up(clip)
    grip = BOX_GRIP * width * left
    tasks = (PlantFeet(), Reach("left_hand", middle + grip, *w[:2]), Reach("right_hand", middle - grip, *w[:2]))
    return Scenario("two_hands_box", tasks, reach=_default_reach(clip, w),
                    note=f"hands {2 * BOX_GRIP:g} shoulder widths apart on a box {BOX_FORWARD:g} arm before the shoulders, "
                         f"rising {rise:g} arm, {_frames(w)}, feet planted")


def _vertical_box(clip, centre, half, bottom, top):
    """(lo, hi) of a box with horizontal ``centre`` (3,), ``half`` its half-width across the
    ground, from height ``bottom`` to ``top`` along the clip's up axis."""
    lo, hi = centre - half, centre + half
    axis, sign = clip.up
    lo[axis], hi[axis] = sorted((sign * bottom, sign * top))
    return lo, hi


def _foot_over_box(clip, centre, height=STEP_HEIGHT, side="right", seconds=1.0, ease_s=0.3):
    """The ``side`` ankle onto a box ``height`` legs high out to its side, the other foot planted."""
    from mocap.edit import PlantFeet, Reach
    from mocap.scene import Box

    w = window(clip, seconds, centre)
    ease = ease_s * w[2]
    mid = (w[0] + w[1]) // 2
    forward, left = (v[mid] for v in body_axes(clip))
    away = left if side == "left" else -left
    other = "left" if side == "right" else "right"
    ankle = clip.table[side]["ankle"]
    floor, leg = clip.sole_floor, clip.leg
    stand = float(np.percentile(mm.heights(clip.positions[clip.judged, ankle], clip.up) - floor, mm.STAND_PERCENTILE))
    foot = mm.horizontal(clip.positions[mid, ankle], clip.up)
    for out in np.arange(STEP_OUT[0], STEP_OUT[1] + 1e-9, 0.1):
        lo, hi = _vertical_box(clip, foot + out * leg * away, STEP_HALF * leg, floor - 0.05 * leg, floor + height * leg)
        clear = all(mm.box_depth(*clip.leg_segments(s), lo, hi).max() == 0.0 for s in ("left", "right"))
        if clear:
            break
    target = 0.5 * (lo + hi)
    target[clip.up[0]] = clip.up[1] * (floor + height * leg + stand)
    tasks = (PlantFeet(feet=(f"{other}_foot",)), Reach(f"{side}_foot", tuple(target), *w[:2], ease_in=ease, ease_out=ease))
    note = (f"{side} ankle onto a box {height:g} leg high, {out:.2f} leg to its {side} at frame {mid}, "
            f"{_frames(w)}, eases {ease:.3g} s, {other} foot planted" + ("" if clear else "; the source's legs enter the box"))
    return Scenario("foot_over_box", tasks, obstacles=(Box("box", tuple(lo), tuple(hi)),),
                    reach=_given_reach(clip, w, ease) if ease else _default_reach(clip, w),
                    free={side: w[:2]}, note=note, boxes=((lo, hi),))


def _raised_floor(clip, legs=RAISE):
    """Both feet planted on the sole floor raised by ``legs`` (negative: lowered)."""
    from mocap.edit import PlantFeet

    raised = clip.sole_floor + legs * clip.leg
    return Scenario("raised_floor", (PlantFeet(floor=raised),), floor=raised,
                    note=f"both feet on the sole floor {'+' if legs >= 0 else '-'} {abs(legs):g} leg ({raised:.4g})")


def _plant_feet(clip):
    from mocap.edit import PlantFeet

    return Scenario("plant_feet", (PlantFeet(),), note="both feet, the capture's floor")


def scenario(clip, name, centre=None, **options):
    """One of the eight ``SCENARIOS`` of a source ``motion_measures.Clip``, its window about the
    ``centre`` frame (default the middle of the motion); ``options`` vary it as a user would (the
    keywords of its builder: ``seconds``, ``share``, ``ease_s``, ``side``, ``direction`` for the
    reaches; ``degrees``, ``seconds`` for the look; ``seconds``, ``rise`` for the two hands;
    ``height``, ``side``, ``seconds``, ``ease_s`` for the box; ``legs`` for the raised floor)."""
    if name in ("plant_feet", "raised_floor"):
        return _plant_feet(clip, **options) if name == "plant_feet" else _raised_floor(clip, **options)
    reaches = {"near_reach": dict(seconds=0.5, share=NEAR), "far_reach_0.5s": dict(seconds=0.5, share=FAR),
               "far_reach_1s": dict(seconds=1.0, share=FAR, ease_s=0.3)}
    if name in reaches:
        return _reach(clip, name, centre=centre, **{**reaches[name], **options})
    return {"look_at": _look_at, "two_hands_box": _two_hands, "foot_over_box": _foot_over_box}[name](clip, centre, **options)


def scenarios(clip, centre=None):
    """The eight scenarios of a source ``motion_measures.Clip``: name -> ``Scenario``, their
    windows about the ``centre`` frame (default the middle of the motion)."""
    return {name: scenario(clip, name, centre) for name in SCENARIOS}


def judge(src, scenario, tmp):
    """Run ``scenario`` on the source ``Clip``, write and reread it, and judge it: a JSON-ready dict
    (``bars``: ``motion_measures.acceptance``; ``unmet``: the library report's; ``error`` where the
    edit refused)."""
    import mocap
    from mocap.edit import edit

    out = dict(note=scenario.note)
    t0 = time.perf_counter()
    try:
        edited, report = edit(src.motion, list(scenario.tasks), obstacles=list(scenario.obstacles))
    except (ValueError, RuntimeError) as e:
        out["error"] = f"{type(e).__name__}: {e}"
        return out
    out["edit_s"] = time.perf_counter() - t0
    out["unmet"] = list(report["unmet"])
    path = Path(tmp) / f"{scenario.name}.bvh"
    mocap.save(edited, path)
    written = mm.Clip(mm.load_quiet(path), ref=src)
    out["bars"] = mm.acceptance(src, written, floor=scenario.floor, reach=scenario.reach, boxes=scenario.boxes,
                                free=scenario.free)
    return out


def run_clip(path, names=None, at=None):
    """Every scenario (``names``, default all) of one clip, their windows centred at the fraction
    ``at`` of its motion (default the middle), the ``ISSUE_CASES`` of the clip (named
    ``scenario@centre``) and the unedited clip against itself: ``{"clip", "frames", "up", ...,
    "scenarios": {name: judged}}``, or ``{"clip", "skipped"}`` for a clip without a humanoid body."""
    motion = mm.load_quiet(path)
    try:
        src = mm.Clip(motion, name=str(path))
    except KeyError as e:
        return dict(clip=Path(path).stem, skipped=f"no humanoid body: {e}")
    result = dict(clip=Path(path).stem, frames=int(motion.n_frames), fps=round(1.0 / src.frame_time, 3),
                  up=("+" if src.up[1] > 0 else "-") + "XYZ"[src.up[0]], leg=src.leg, tpose_frame0=bool(src.tpose),
                  sole_floor=src.sole_floor, scenarios={})
    result["scenarios"][UNEDITED] = dict(note="the source against itself", bars=mm.acceptance(src, mm.Clip(motion, ref=src)))
    centre = None if at is None else src.first + int(round(at * (motion.n_frames - src.first)))
    cases = [(n, n, centre) for n in names or SCENARIOS]
    cases += [(f"{n}@{c}", n, c) for clip, n, c in ISSUE_CASES if clip == Path(path).stem and at is None and not names]
    with tempfile.TemporaryDirectory() as tmp:
        for key, name, c in cases:
            result["scenarios"][key] = judge(src, scenarios(src, c)[name], tmp)
    return result


def _cell(bar):
    if bar["ok"]:
        return "pass"
    frames = bar["frames"].split(",")
    where = ",".join(frames[:2]) + ("…" if len(frames) > 2 else "")
    return f"{bar['text']} [{where}]" if where else bar["text"]


def table(results):
    """The text table clip x scenario x bar, one row per clip and scenario."""
    head = ["clip", "scenario", *mm.BARS]
    rows = []
    for r in results:
        if "skipped" in r:
            rows.append([r["clip"], "-", r["skipped"]])
            continue
        for name, s in r["scenarios"].items():
            rows.append([r["clip"], name, *([_cell(s["bars"][b]) for b in mm.BARS] if "bars" in s else [s["error"]])])
    widths = [max(len(row[i]) for row in [head, *rows] if i < len(row)) for i in range(len(head))]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(row, widths)).rstrip() for row in [head, *rows])


SHORT = dict(backwards="back {:.0f}f", hyperextension="hyper +{:.0f}°", speed="speed {:.2f}x", travel="travel {:.2f}x",
             head_yaw="yaw {:.0f}°", head_turn="turn {:.0f}°", soles="soles {:.3f}L", boxes="box {:.3f}L", shins="shins {:.2f}x",
             hands="hands {:.3f}L", knee_dips="dips +{:.0f}")


def matrix(results):
    """A Markdown table clip x scenario; each cell ``pass`` or its failing bars, shortly (the
    number against the bar: frames, degrees, x its limit, legs)."""
    names = list(dict.fromkeys(n for r in results for n in r.get("scenarios", {})))
    lines = ["| clip | " + " | ".join(names) + " |", "|" + "---|" * (len(names) + 1)]
    for r in results:
        cells = []
        for n in names:
            s = r.get("scenarios", {}).get(n)
            bad = [] if s is None or "bars" not in s else [SHORT[b].format(v["value"]) for b, v in s["bars"].items() if not v["ok"]]
            cells.append("-" if s is None else "error" if "error" in s else ", ".join(bad) or "pass")
        lines.append(f"| {r['clip']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def failures(results):
    """``{"clip/scenario": "bar: text; ..."}`` for every scenario that fails a bar or errs: what
    the acceptance tests mark as expected to fail (``tests/natural_baseline.json``)."""
    out = {}
    for r in results:
        for name, s in r.get("scenarios", {}).items():
            bad = [f"{b}: {bar['text']}" for b, bar in s.get("bars", {}).items() if not bar["ok"]]
            if "error" in s or bad:
                out[f"{r['clip']}/{name}"] = s.get("error") or "; ".join(bad)
    return out


def summary(results):
    """Per scenario and bar, how many clips fail it: ``{scenario: {bar: [clip, ...]}}``."""
    out = {}
    for r in results:
        for name, s in r.get("scenarios", {}).items():
            for b, bar in s.get("bars", {}).items():
                if not bar["ok"]:
                    out.setdefault(name, {}).setdefault(b, []).append(r["clip"])
    return out


def main(argv=None):
    from conftest import CLIPS

    ap = argparse.ArgumentParser(prog="python -m tests.natural_scenarios", description=__doc__.split("\n")[0])
    ap.add_argument("clips", nargs="*", type=Path, help="BVH files (default: every clip of tests/conftest.CLIPS)")
    ap.add_argument("--scenario", action="append", choices=SCENARIOS, help="only these scenarios (repeatable)")
    ap.add_argument("--at", type=float, help="centre the windows at this fraction of the motion (default 0.5)")
    ap.add_argument("--json", type=Path, help="write every measure to this JSON file")
    ap.add_argument("--baseline", type=Path, help="write the failing scenarios and their reasons to this JSON file")
    ap.add_argument("--markdown", action="store_true", help="print a Markdown table clip x scenario and the failures")
    args = ap.parse_args(argv)
    results = [run_clip(p, args.scenario, args.at) for p in (args.clips or CLIPS)]
    if args.markdown:
        print(matrix(results) + "\n\n" + "\n".join(f"- `{k}`: {v}" for k, v in failures(results).items()))
    else:
        print(table(results))
    if args.json:
        args.json.write_text(json.dumps(results, indent=1, default=float))
    if args.baseline:
        args.baseline.write_text(json.dumps(failures(results), indent=1, sort_keys=True) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
