"""Look-at as a user tries it (issue 24): up and down 30/60/80 degrees, behind (150 to 180 degrees,
both sides), 70 degrees left, a target crossing the body in front and behind, with and without
the trunk's help (``LookAt(chest=0.5)``), over 0.5, 1 and 2 s windows, eases 0 and default, on
every humanoid corpus clip; judged on the written file by ``tests/motion_measures.acceptance``
(default eases: the harness's allowance, a third of the window; eases 0: none), plus the head's
peak angular speed from the chest over the window against the issue's bound (the source's peak
plus 1.875 x the head's largest turn from the source / the ease time, or the larger of 2.5 x
the source's peak and 360 deg/s).

``python -m bench.look_sweep [--clip NAME ...] [--case SUBSTRING ...] [--window S ...] [--ease 0|default ...]``:
one line per clip x case, ``pass`` or the failing bars; a count at the end.
"""

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import motion_measures as mm  # noqa: E402
import natural_scenarios as ns  # noqa: E402

TARGETS = {  # name: (yaw deg left of forward, elevation deg), or a crossing: (yaw from, yaw to)
    **{f"up{e}": (0.0, float(e)) for e in (30, 60, 80)},
    **{f"down{e}": (0.0, -float(e)) for e in (30, 60, 80)},
    "left70": (70.0, 0.0),
    **{f"behind{a}{s}": (a * (1.0 if s == "L" else -1.0), 0.0) for a in (150, 165) for s in ("L", "R")},
    "behind180": (180.0, 0.0),
}
CROSSINGS = {"across_front": (80.0, -80.0), "across_behind": (120.0, 240.0)}
CHEST = ("left70", "behind165L", "across_behind")


def _direction(clip, f, yaw_deg, elev_deg):
    fwd, left = (v[f] for v in ns.body_axes(clip))
    a, e = np.radians(yaw_deg), np.radians(elev_deg)
    return np.cos(e) * (np.cos(a) * fwd + np.sin(a) * left) + np.sin(e) * ns._up(clip)


def cases(clip, windows=(0.5, 1.0, 2.0), eases=("0", "default")):
    """``{key: (LookAt, reach allowance or None, window)}``."""
    from mocap.edit import LookAt

    out = {}
    for sec in windows:
        w = ns.window(clip, sec)
        head = clip.positions[w[0], clip.table["head"]]
        n = w[1] - w[0]
        for ease in eases:
            kw = {} if ease == "default" else dict(ease_in=0.0, ease_out=0.0)
            reach = ns._default_reach(clip, w) if ease == "default" else None
            targets = {k: head + 2.0 * clip.leg * _direction(clip, w[0], *v) for k, v in TARGETS.items()}
            for k, (a, b) in CROSSINGS.items():
                yaws = np.linspace(a, b, n)
                targets[k] = head + 2.0 * clip.leg * np.stack([_direction(clip, w[0], y, 0.0) for y in yaws])
            for k, t in targets.items():
                for chest in (0.0, 0.5) if k in CHEST else (0.0,):
                    key = f"{k}{'_chest0.5' if chest else ''}_{sec:g}s_ease{ease}"
                    out[key] = (LookAt(tuple(map(tuple, np.reshape(t, (-1, 3)))) if np.ndim(t) == 2 else tuple(t),
                                       *w[:2], chest=chest, **kw), reach, w)
    return out


def head_pace(src, out, w, reach):
    """``(peak, bound)`` deg/s: the head's angular speed from the chest over the window ``w`` (and
    a frame each side) on the written ``out``, and the issue's bound for it."""
    ft = src.frame_time
    a, b = max(w[0] - 1, 1), min(w[1] + 1, len(src.positions))
    speed_e, speed_s = (np.nan_to_num(mm.head_turn(c.head_relative)) / ft for c in (out, src))
    own = float(speed_s[src.judged].max())
    bound = max(mm.SPEED_RATIO * own, mm.SPEED_FLOOR)
    if reach is not None:
        h0, h1 = reach["hold"]
        turn = float(mm.turn_angle(src.head_relative[h0:h1], out.head_relative[h0:h1]).max())
        bound = max(bound, own + mm.ALLOWANCE * mm.MIN_JERK_PEAK * turn / reach["ease_s"])
    return float(speed_e[a:b].max()), bound


def clip_path(name):
    """The path of the corpus clip ``name`` (``tests/conftest.CLIPS``)."""
    from conftest import CLIPS

    for p in CLIPS:
        if p.stem == name:
            return p
    raise FileNotFoundError(name)


def run(name, only=None, windows=(0.5, 1.0, 2.0), eases=("0", "default")):
    import mocap
    from mocap.edit import edit

    src = mm.Clip(mm.load_quiet(clip_path(name)), name=name)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for key, (task, reach, w) in cases(src, windows, eases).items():
            if only and not any(o in key for o in only):
                continue
            edited, report = edit(src.motion, [task])
            p = Path(tmp) / "out.bvh"
            mocap.save(edited, p)
            out = mm.Clip(mm.load_quiet(p), ref=src)
            bars = mm.acceptance(src, out, reach=reach)
            bad = [f"{b}={v['text']}" for b, v in bars.items() if not v["ok"]]
            pace, bound = head_pace(src, out, w, reach)
            if pace > bound:
                bad.append(f"head-pace={pace:.0f}>{bound:.0f}")
            rows.append((name, key, not bad))
            print(f"{name} {key} w={w[:2]} head {pace:.0f}/{bound:.0f} deg/s unmet={len(report['unmet'])}: "
                  + ("; ".join(bad) or "pass"), flush=True)
    return rows


def main(argv=None):
    from conftest import CLIPS

    ap = argparse.ArgumentParser()
    ap.add_argument("--clip", action="append")
    ap.add_argument("--case", action="append")
    ap.add_argument("--window", action="append", type=float)
    ap.add_argument("--ease", action="append", choices=("0", "default"))
    a = ap.parse_args(argv)
    rows = []
    for p in CLIPS:
        if a.clip and p.stem not in a.clip:
            continue
        try:
            mm.Clip(mm.load_quiet(p), name=p.stem)
        except KeyError:
            continue
        rows += run(p.stem, a.case, tuple(a.window or (0.5, 1.0, 2.0)), tuple(a.ease or ("0", "default")))
    print(f"{sum(ok for *_, ok in rows)}/{len(rows)} pass")


if __name__ == "__main__":
    main()
