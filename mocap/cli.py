"""The ``mocap`` command line. Exit status: 0 success, 1 bad input, 2 bad usage."""

import argparse
import io
import json
import sys
import time
import warnings
from importlib import resources
from pathlib import Path

import numpy as np

from mocap.bvh_reader import BVHParseError, load
from mocap.bvh_writer import save
from mocap.files import atomic_write, check_not_input

SAMPLE = "cmu_12_01_walk.bvh"


def sample_path():
    """Path of the bundled CMU walk clip (see ``mocap/data/ATTRIBUTION.md``)."""
    return Path(resources.files("mocap") / "data" / SAMPLE)


def frame_range(text):
    """``START:STOP[:STEP]`` (any part may be empty) -> ``slice``; half-open like Python."""
    parts = text.split(":")
    if len(parts) not in (2, 3):
        raise argparse.ArgumentTypeError(f"expected START:STOP or START:STOP:STEP, found {text!r}")
    try:
        values = [int(p) if p.strip() else None for p in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected whole numbers in START:STOP[:STEP], found {text!r}") from None
    if len(values) == 3 and values[2] is not None and values[2] <= 0:
        raise argparse.ArgumentTypeError(f"STEP must be positive, found {values[2]}")
    return slice(*values)


def summary(motion, pose=None):
    """A JSON-ready description of a loaded clip (``pose``: its full FK, if already computed)."""
    sk = motion.skeleton
    orders = {}
    for j in np.flatnonzero(~sk.end_site):
        order = sk.rotation_order(j) or "none"
        orders[order] = orders.get(order, 0) + 1
    pose = motion.fk() if pose is None else pose
    if motion.n_frames:
        lo, hi = pose.positions.min((0, 1)).tolist(), pose.positions.max((0, 1)).tolist()
    else:
        lo = hi = None
    return {
        "file": motion.source,
        "joints": int((~sk.end_site).sum()),
        "end_sites": int(sk.end_site.sum()),
        "roots": [sk.names[j] for j in np.flatnonzero(sk.parents < 0)],
        "channels_per_frame": sk.n_channels,
        "rotation_orders": orders,
        "frames": motion.n_frames,
        "frame_time": motion.frame_time,
        "fps": 1.0 / motion.frame_time,
        "duration_s": motion.duration,
        "bounding_box": {"min": lo, "max": hi},
        "joint_names": [sk.names[j] for j in np.flatnonzero(~sk.end_site)],
        "warnings": list(motion.warnings),
    }


def _print_summary(s, out):
    orders = ", ".join(f"{o} x{n}" for o, n in s["rotation_orders"].items())
    print(f"{s['file']}", file=out)
    print(f"  joints: {s['joints']} (+{s['end_sites']} End Sites), roots: {', '.join(s['roots'])}", file=out)
    print(f"  channels: {s['channels_per_frame']} per frame; rotation orders: {orders}", file=out)
    print(f"  frames: {s['frames']} at {s['frame_time']:g} s ({s['fps']:.3f} fps), {s['duration_s']:.3f} s", file=out)
    box = s["bounding_box"]
    if box["min"] is not None:
        fmt = lambda v: "(" + ", ".join(f"{x:.3f}" for x in v) + ")"  # noqa: E731
        print(f"  bounding box: {fmt(box['min'])} to {fmt(box['max'])}", file=out)


def write_npz(path, motion, frames=slice(None), pose=None):
    """World positions and rotations of ``motion[frames]`` (every joint and End Site) to ``path``
    (``pose``: that FK, if already computed)."""
    pose = motion.fk(frames) if pose is None else pose
    sk = motion.skeleton
    arrays = {
        "positions": pose.positions,
        "rotations": pose.rotations,
        "names": np.array(sk.names),
        "parents": sk.parents,
        "end_site": sk.end_site,
        "frames": pose.frames,
        "frame_time": np.float64(motion.frame_time),
    }
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    atomic_write(path, lambda f: f.write(buffer.getbuffer()))
    return pose


def cmd_info(args):
    s = summary(load(args.file))
    if args.json:
        print(json.dumps(s, indent=2))
    else:
        _print_summary(s, sys.stdout)


def cmd_fk(args):
    motion = load(args.file)
    check_not_input(args.output, [args.file])
    pose = write_npz(args.output, motion, args.frames)
    print(f"{args.output}: positions {pose.positions.shape}, rotations {pose.rotations.shape}")


def cmd_convert(args):
    motion = load(args.input)
    save(motion, args.output, overwrite_input=args.force)
    print(f"{args.output}: {motion.n_frames} frames")


def cmd_demo(args):
    """The main job on the bundled clip: load, summarise, FK, write .npz and a round-tripped .bvh."""
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    path = args.file or sample_path()
    load(path).fk()  # the first run compiles the kernels (cached on disk); time the warm ones
    t0 = time.perf_counter()
    motion = load(path)
    t_load = time.perf_counter() - t0
    stem = Path(motion.source).stem
    t0 = time.perf_counter()
    pose = write_npz(out / f"{stem}.npz", motion)
    t_fk = time.perf_counter() - t0
    _print_summary(summary(motion, pose), sys.stdout)
    bvh_out = out / f"{stem}.roundtrip.bvh"
    save(motion, bvh_out)
    again = load(bvh_out)
    same = np.array_equal(again.channels.view(np.uint64), motion.channels.view(np.uint64))
    print(f"  loaded in {t_load * 1e3:.1f} ms; FK + .npz of {pose.positions.shape} in {t_fk * 1e3:.1f} ms")
    print(f"wrote {out / f'{stem}.npz'} and {bvh_out} (round trip {'bit-identical' if same else 'DIFFERS'})")
    if not same:
        raise RuntimeError("the round-tripped BVH does not read back bit-identical")


def parser():
    p = argparse.ArgumentParser(prog="mocap", description="Edit motion capture (BVH) with FABRIK inverse kinematics.")
    p.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    s = sub.add_parser("info", help="describe a BVH file", description="Joints, channels, frames, bounding box, warnings.")
    s.add_argument("file")
    s.add_argument("--json", action="store_true", help="print JSON")
    s.set_defaults(run=cmd_info)

    s = sub.add_parser("fk", help="world positions and rotations to .npz",
                       description="Forward kinematics of every joint and End Site (End Sites named '<parent>{end}').")
    s.add_argument("file")
    s.add_argument("-o", "--output", required=True, help="output .npz")
    s.add_argument("--frames", type=frame_range, default=slice(None), help="START:STOP (half-open), default all")
    s.set_defaults(run=cmd_fk)

    s = sub.add_parser("convert", help="normalised rewrite of a BVH file", description="Read and write back (round trip).")
    s.add_argument("input")
    s.add_argument("output")
    s.add_argument("--force", action="store_true", help="allow OUTPUT to be INPUT")
    s.set_defaults(run=cmd_convert)

    s = sub.add_parser("demo", help="the main job on the bundled CMU walk (or FILE)",
                       description="Load, summarise, FK, write .npz and a round-tripped .bvh into --out.")
    s.add_argument("file", nargs="?", help="a BVH file (default: the bundled CMU 12_01 walk)")
    s.add_argument("--out", default="out", help="output folder (default: out)")
    s.set_defaults(run=cmd_demo)
    return p


def main(argv=None):
    args = parser().parse_args(argv)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            args.run(args)
            status = 0
        except (BVHParseError, OSError, ValueError, KeyError, RuntimeError) as e:
            if args.debug:
                raise
            message = e.args[0] if isinstance(e, KeyError) and e.args else e
            print(f"mocap: error: {message}", file=sys.stderr)
            status = 1
        finally:
            for w in caught:
                print(f"mocap: warning: {w.message}", file=sys.stderr)
    return status


if __name__ == "__main__":
    sys.exit(main())
