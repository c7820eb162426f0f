"""Issue 24's eight scenarios varied as a user would, judged by the harness's own judge
(``tests/natural_scenarios.judge``: FK of the written file by ``tests/motion_measures.py``).

Variations (``variations()``): window placement, window length, the unreachable reach's distance
and direction, the near reach's distance, eases, look-at angles both sides, box heights, raised and
lowered floors, a faster two-hand box, the right hand and the left foot; and clips transformed as
an unseen dataset would be (``TRANSFORMS``: units x0.01 / x100, Z-up, resampled to 30 / 60 fps,
mirrored), each run with the eight scenarios centred. The grid is sampled: each variation runs
on ``--clips-each`` clips (rotating through the corpus), each transform on ``--transform-clips``.

``python -m bench.issue24_sweep [CLIP ...] [--only TEXT] [--clips-each N] [--transform-clips N]
[--no-transforms] [--jsonl OUT]``: prints one line per case as it goes and, at the end, the
Markdown table of failures (clip, variation, bar, value against its limit, the judge's text).
``--only`` keeps the cases whose label contains TEXT (e.g. ``--only "far_reach_1s share=4"``),
which with a clip named reproduces one case.
"""

import argparse
import json
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

import motion_measures as mm  # noqa: E402
import natural_scenarios as ns  # noqa: E402

WINDOWED = ("near_reach", "far_reach_0.5s", "far_reach_1s", "look_at", "two_hands_box", "foot_over_box")
TRANSFORMS = ("units x0.01", "units x100", "z-up", "30 fps", "60 fps", "mirror")


def variations():
    """``[(scenario, options, at)]``: ``options`` for ``natural_scenarios.scenario``, ``at`` the
    window's centre as a fraction of the motion (None: the middle)."""
    out = [(n, {}, at) for at in (0.15, 0.25, 0.75, 0.85) for n in WINDOWED]
    out += [(n, dict(seconds=s), None) for s in (0.5, 1.0, 2.0, 3.0) for n in WINDOWED
            if (n, s) not in (("near_reach", 0.5), ("far_reach_0.5s", 0.5), ("far_reach_1s", 1.0), ("look_at", 1.0),
                              ("two_hands_box", 1.0), ("foot_over_box", 1.0), ("far_reach_0.5s", 1.0))]
    out += [(n, dict(share=d, direction=w), None) for n in ("far_reach_0.5s", "far_reach_1s") for d in (1.5, 2.5, 4.0)
            for w in ns.DIRECTIONS[1:]]
    out += [("near_reach", dict(share=d, direction=w), None) for d in (0.2, 0.5) for w in ("up_out", "forward", "side")]
    out += [(n, dict(ease_s=e), None) for n in ("near_reach", "far_reach_1s", "foot_over_box") for e in (0.0, 0.1, 0.5)]
    out += [("near_reach", dict(seconds=1.0, ease_s=e), None) for e in (0.0, 0.1, 0.5)]
    out += [("look_at", dict(degrees=s * d), None) for d in (40.0, 70.0, 110.0) for s in (1, -1) if s * d != ns.LOOK_DEG]
    out += [("foot_over_box", dict(height=h, side=s), None) for h in (0.15, 0.25, 0.4) for s in ("left", "right")
            if (h, s) != (ns.STEP_HEIGHT, "right")]
    out += [("raised_floor", dict(legs=h), None) for h in (0.05, 0.3, -0.1)]
    out += [("two_hands_box", dict(rise=r, seconds=s), None) for r, s in ((0.3, 1.0), (0.5, 1.0), (0.3, 0.5))]
    out += [(n, dict(side="right"), None) for n in ("near_reach", "far_reach_0.5s", "far_reach_1s")]
    return out


def label(name, options, at):
    opts = " ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in options.items())
    return " ".join(x for x in (name, opts, "" if at is None else f"at={at:g}") if x)


def _scaled_units(motion, factor):
    sk = motion.skeleton
    channels = motion.channels.copy()
    channels[:, sk.pos_cols[sk.pos_cols >= 0]] *= factor
    return replace(motion, skeleton=replace(sk, offsets=sk.offsets * factor), channels=channels)


def _z_up(motion):
    """The clip turned +90 degrees about X at the root (a Y-up capture written Z-up)."""
    from scipy.spatial.transform import Rotation

    sk = motion.skeleton
    turn = Rotation.from_euler("x", 90.0, degrees=True)
    channels = motion.channels.copy()
    pos = sk.pos_cols[0]
    channels[:, pos] = turn.apply(channels[:, pos])
    rot, order = sk.rot_cols[0], sk.rotation_order(0)
    channels[:, rot] = (turn * Rotation.from_euler(order, channels[:, rot], degrees=True)).as_euler(order, degrees=True)
    offsets = sk.offsets.copy()
    offsets[0] = turn.apply(offsets[0])
    return replace(motion, skeleton=replace(sk, offsets=offsets), channels=channels)


def transformed(motion, how):
    """``motion`` as an unseen dataset might give it (one of ``TRANSFORMS``)."""
    if how.startswith("units"):
        return _scaled_units(motion, float(how.split("x")[1]))
    if how == "z-up":
        return _z_up(motion)
    if how.endswith("fps"):
        from mocap.toolkit.resample import resample

        return resample(motion, float(how.split()[0]))
    from mocap.toolkit.mirror import mirror

    return mirror(motion)


def _source(path, how, tmp):
    """The source ``Clip``: the file, or its transform written and read back."""
    import mocap

    motion = mm.load_quiet(path)
    if how is not None:
        path = Path(tmp) / f"{Path(path).stem}-{how.replace(' ', '_')}.bvh"
        mocap.save(transformed(motion, how), path)
        motion = mm.load_quiet(path)
    return mm.Clip(motion, name=str(path))


def _humanoid(path):
    try:
        mm.humanoid_table(mm.load_quiet(path).skeleton.names)
        return True
    except KeyError:
        return False


def cases(clips, clips_each, transform_clips, transforms=True):
    """``[(clip path, transform or None, scenario, options, at)]``: each variation on ``clips_each``
    clips and each transform's eight scenarios on ``transform_clips``, rotating through ``clips``."""
    out, k = [], 0
    for name, options, at in variations():
        for _ in range(min(clips_each, len(clips))):
            out.append((clips[k % len(clips)], None, name, options, at))
            k += 1
    for how in TRANSFORMS if transforms else ():
        for _ in range(min(transform_clips, len(clips))):
            out += [(clips[k % len(clips)], how, n, {}, None) for n in ns.SCENARIOS]
            k += 1
    return out


def run(selected, jsonl=None):
    """Judge every case (grouped by clip and transform, the source measured once): the list of
    ``{"clip", "transform", "variation", "bars" | "error" | "skipped", "edit_s", "unmet"}``."""
    results, groups = [], {}
    for c in selected:
        groups.setdefault(c[:2], []).append(c)
    with tempfile.TemporaryDirectory() as tmp:
        for (path, how), group in groups.items():
            try:
                src = _source(path, how, tmp)
            except KeyError as e:
                results.append(dict(clip=Path(path).stem, transform=how, variation="-", skipped=f"no humanoid body: {e}"))
                continue
            for _, _, name, options, at in group:
                centre = None if at is None else src.first + int(round(at * (len(src.positions) - src.first)))
                t0 = time.perf_counter()
                try:
                    r = ns.judge(src, ns.scenario(src, name, centre, **options), tmp)
                except Exception as e:  # a crash is a finding (the library must never raise a traceback)
                    r = dict(error=f"crash: {type(e).__name__}: {e}")
                r.update(clip=Path(path).stem, transform=how, variation=label(name, options, at), wall_s=time.perf_counter() - t0)
                results.append(r)
                bad = [b for b, v in r.get("bars", {}).items() if not v["ok"]]
                print(f"{r['clip']:40s} {how or '':12s} {r['variation']:45s} {r.get('error') or ', '.join(bad) or 'pass'}"
                      f"  ({r['wall_s']:.1f} s)", flush=True)
                if jsonl:
                    with open(jsonl, "a") as f:
                        f.write(json.dumps(r, default=float) + "\n")
    return results


def failure_rows(results):
    """Markdown rows of every failing bar: clip, transform, variation, bar, value / limit, text."""
    rows = ["| clip | transform | variation | bar | value (limit) | judge's text |", "|---|---|---|---|---|---|"]
    for r in results:
        if "error" in r:
            rows.append(f"| {r['clip']} | {r['transform'] or ''} | {r['variation']} | error | | {r['error']} |")
        for b, v in r.get("bars", {}).items():
            if not v["ok"]:
                rows.append(f"| {r['clip']} | {r['transform'] or ''} | {r['variation']} | {b} | {v['value']:.3g} ({v['limit']:g}) "
                            f"| {v['text']} |")
    return "\n".join(rows)


def main(argv=None):
    from conftest import CLIPS

    ap = argparse.ArgumentParser(prog="python -m bench.issue24_sweep", description=__doc__.split("\n")[0])
    ap.add_argument("clips", nargs="*", type=Path, help="BVH files (default: every clip of tests/conftest.CLIPS)")
    ap.add_argument("--only", action="append", help="only the cases whose label contains this text (repeatable: any)")
    ap.add_argument("--clips-each", type=int, default=2, help="clips per variation (default 2)")
    ap.add_argument("--transform-clips", type=int, default=2, help="clips per transform (default 2)")
    ap.add_argument("--no-transforms", action="store_true", help="leave the transformed clips out")
    ap.add_argument("--jsonl", type=Path, help="append each case's judged result to this file as it is made")
    args = ap.parse_args(argv)
    clips = [p for p in args.clips or CLIPS if _humanoid(p)]
    selected = cases(clips, args.clips_each, args.transform_clips, not args.no_transforms)
    if args.only:
        selected = [c for c in selected if any(t in f"{label(*c[2:])} {c[1] or ''}" for t in args.only)]
    results = run(selected, args.jsonl)
    print("\n" + failure_rows(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
