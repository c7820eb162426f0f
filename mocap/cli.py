"""The ``mocap`` command line. Exit status: 0 success, 1 bad input, 2 bad usage."""

import argparse
import json
import os
import sys
import warnings
from pathlib import Path

from mocap import ops
from mocap.files import check_outputs
from mocap.messages import one_line, shown
from mocap.ops import UsageError, sample_path
from mocap.ops.drawing import MAX_SHEET_PIXELS, needs, room, user_body

__all__ = ["UsageError", "main", "parser", "sample_path"]

SHOWN_NAMES = 200  # joint names ``mocap info`` prints at most


def frame_range(text):
    """``START:STOP[:STEP]`` (any part may be empty) -> ``slice``; half-open like Python."""
    parts = text.split(":")
    if len(parts) not in (2, 3):
        raise argparse.ArgumentTypeError(f"expected START:STOP or START:STOP:STEP, found {text!r}")
    try:
        values = [int(p) if p.strip() else None for p in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected whole numbers in START:STOP[:STEP], found {text!r}") from None
    if any(v is not None and abs(v) >= 1 << 62 for v in values):
        raise argparse.ArgumentTypeError(f"frame numbers must lie within +-2**62, found {text[:40]!r}")
    if len(values) == 3 and values[2] is not None and values[2] <= 0:
        raise argparse.ArgumentTypeError(f"STEP must be positive, found {values[2]}")
    return slice(*values)


def look_spec(text):
    """``START:STOP=X,Y,Z`` -> ``(start, stop, (x, y, z))``."""
    return reach_spec("head@" + text)[1:]


def reach_spec(text):
    """``EFFECTOR@START:STOP=X,Y,Z`` -> ``(effector, start, stop, (x, y, z))``."""
    import numpy as np

    try:
        effector, rest = text.split("@", 1)
        frames, point = rest.split("=", 1)
        start, stop = (int(v) for v in frames.split(":"))
        xyz = tuple(float(v) for v in point.split(","))
        if len(xyz) != 3 or not effector or not np.isfinite(xyz).all():
            raise ValueError
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected EFFECTOR@START:STOP=X,Y,Z (e.g. left_hand@300:350=10,15,3), found {text!r}") from None
    return effector, start, stop, xyz


MAX_TRIANGLES = 1_000_000  # the largest body mesh asked for (about 1.6 s and 250 MB to build)


def finite_number(text):
    """A finite float (argparse's error for nan, inf or 1e999)."""
    import numpy as np

    try:
        value = float(text)
        if not np.isfinite(value):
            raise ValueError
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a finite number, found {shown(text)}") from None
    return value


def share(text):
    """A number in [0, 1]."""
    value = finite_number(text)
    if not 0 <= value <= 1:
        raise argparse.ArgumentTypeError(f"expected a share in [0, 1], found {shown(text)}")
    return value


def triangle_count(text):
    """A whole number of triangles in [1, MAX_TRIANGLES]."""
    try:
        value = int(text)
        if not 1 <= value <= MAX_TRIANGLES:
            raise ValueError
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number from 1 to {MAX_TRIANGLES}, found {shown(text)}") from None
    return value


def worker_count(text):
    """A whole number of workers, 1 or more."""
    try:
        value = int(text)
        if value < 1:
            raise ValueError
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number of workers, 1 or more, found {shown(text)}") from None
    return value


def _print_summary(s, out):
    orders = ", ".join(f"{o} x{n}" for o, n in s["rotation_orders"].items())
    print(f"{s['file']}", file=out)
    print(f"  joints: {s['joints']} (+{s['end_sites']} End Sites), roots: {', '.join(s['roots'])}", file=out)
    print(f"  channels: {s['channels_per_frame']} per frame; rotation orders: {orders}", file=out)
    print(f"  frames: {s['n_frames']} at {s['frame_time']:g} s ({s['fps']:.3f} fps), {s['duration_s']:.3f} s", file=out)
    box = s["bounding_box"]
    if box["min"] is not None:
        fmt = lambda v: "(" + ", ".join(f"{x:.3f}" for x in v) + ")"  # noqa: E731
        print(f"  bounding box: {fmt(box['min'])} to {fmt(box['max'])}", file=out)
    if s["mapping"] is not None:
        up = f"up axis {s['up']} (detected: the head above the feet)" if s["up"] else "no frames to find its up axis in"
        print(f"  humanoid: mapping {s['mapping']}, {up}", file=out)
        if s["height"]:
            scale = (f"{s['units']}, by the size of a person" if s["units"] else
                     f"in no usual unit: 1 unit is about {1.7 / s['height'] * 100:.3g} cm if it is 1.7 m tall")
            print(f"  height: about {s['height']:.4g} units ({scale})", file=out)
        print(f"  body parts: {', '.join(f'{role} {name}' for role, name in s['body_parts'].items())}", file=out)
    names = s["joint_names"]
    more = f", ... and {len(names) - SHOWN_NAMES:,} more (mocap info --json lists them all)" if len(names) > SHOWN_NAMES else ""
    print(f"  joint names: {', '.join(names[:SHOWN_NAMES])}{more}", file=out)


def _run(operation, args, *paths):
    """``operation`` (a function of ``mocap.ops``) on ``paths``, with its options as parsed."""
    return operation(*paths, **{name: getattr(args, name) for name in ops.options(operation)})


def cmd_info(args):
    s = _run(ops.info, args, args.file).report
    if args.json:
        print(json.dumps(s, indent=2))
    else:
        _print_summary(s, sys.stdout)


def cmd_fk(args):
    shapes = _run(ops.fk, args, args.file, args.output).report
    print(f"{args.output}: positions {shapes['positions']}, rotations {shapes['rotations']}")


def cmd_convert(args):
    print(f"{args.output}: {_run(ops.convert, args, args.input, args.output).n_frames} frames")


def _print_edited(output, n_frames, report):
    """What ``mocap edit`` says of the clip it wrote to ``output``."""
    mapping = "no humanoid mapping: each joint moved by FABRIK from its grandparent" if report["mapping"] is None else \
        f"mapping {report['mapping']}"
    print(f"{output}: {n_frames} frames ({mapping})")
    _print_edit(report, sys.stdout)


def _print_edit(report, out):
    if report["mapping"] is None:  # joints' reaches (``mocap.edit.joint_reach``)
        for task in report["tasks"]:
            start, stop = task["window"]
            print(f"  reach {task['effector']} [{start}, {stop}) from {task['base']}: {task['reached']:.0%} of frames within "
                  f"tolerance (max residual {task['max_residual']:.3g})", file=out)
        for line in report["unmet"]:
            print(f"  not met: {line}", file=out)
        return
    print(f"  up axis {report['up']}; leg {report['leg_length']:.4g}", file=out)
    for task in report["tasks"]:
        start, stop = task["window"]
        if task["type"] == "LookAt":
            print(f"  look at [{start}, {stop}): {task['reached']:.0%} of {task['n_held_frames']} held frames within 0.5 degrees "
                  f"(max {task['max_held_angle_error_deg']:.3g}; {task['n_clamped_frames']} clamped at the neck's limit)", file=out)
        elif task["type"] == "Reach":
            print(f"  reach {task['effector']} ({task['joint']}) [{start}, {stop}): {task['reached']:.0%} of frames within tolerance "
                  f"(max residual {task['max_residual']:.3g}, {task['max_goal_distance']:.3g} from the goal while held); "
                  f"trunk lean up to {task['max_trunk_lean_deg']:.1f} degrees, pelvis carried up to {task['max_pelvis_carry']:.3g}"
                  + ("" if not task["governed"] else "; the speed governor eased it in and out over {} and {} frames, {:.0%} of "
                     "the way".format(*task["governed"]["ease_frames"], task["governed"]["share_of_the_way"])), file=out)
        else:
            for foot, f in task["feet"].items():
                before, after = f["skate_before"], f["skate_after"]
                print(f"  plant {foot} ({f['joint']}) [{start}, {stop}): {f['n_contact_frames']} contact frames (heel "
                      f"{f['n_heel_frames']}, toe {f['n_toe_frames']}), {f['reached']:.0%} held; pivot skate "
                      f"{before['pivot_skate']:.3g} -> {after['pivot_skate']:.3g} per s, skating frames {before['n_skating_frames']} "
                      f"-> {after['n_skating_frames']}",
                      file=out)
    broken = {role: v["edited"] for role, v in report["limit_violations"].items() if v["edited"]}
    print(f"  joint limits broken by the edit (frames): {broken or 'none'}", file=out)
    for name, depth in report["penetration"].items():
        print(f"  deepest into {name}: {depth['edited']:.3g} (the capture: {depth['source']:.3g})", file=out)
    worst = max(report.get("continuity", {}).items(), key=lambda kv: kv[1]["acceleration_ratio"], default=None)
    if worst:
        print(f"  steepest joint: {worst[0]} ({worst[1]['joint']}), peak angular acceleration {worst[1]['acceleration_ratio']:.2f}x the source's "
              f"robust peak", file=out)
    print(f"  bone lengths changed by at most {report['max_bone_length_change']:.1e}; elbows or knees reversed: "
          f"{report['hinge_reversals']}; {report['n_edited_frames']} frames and {len(report['edited_joints'])} joints edited "
          f"in {report['time_s']:.3f} s ({report['frames_per_s']:,.0f} frames/s)", file=out)
    for line in report["unmet"]:
        print(f"  not met: {line}", file=out)


def cmd_edit(args):
    if args.example:
        from mocap.edit import script as edit_script

        found = edit_script.examples()
        if args.example not in found:
            raise UsageError(f"no example {args.example!r}; examples: {', '.join(found)}")
        print(found[args.example].read_text(), end="")
        return
    if args.input is None or args.output is None:
        raise UsageError("edit needs IN.bvh and -o OUT.bvh (or --example)")
    done = _run(ops.edit, args, args.input, args.output, args.report, args.plot)
    _print_edited(args.output, done.n_frames, done.report)
    if args.plot:
        print(f"{args.plot}: the report's picture")
    return 0 if done.met else 1


def cmd_plot(args):
    done = _run(ops.plot, args, args.report, args.output)
    print(f"{args.output}: {', '.join(done.report['panels'])}")


def up_spec(text):
    """``y``, ``z``, ``-y`` ... -> ``Up`` (argparse's error where it is not one)."""
    from mocap.up_axis import Up

    try:
        return Up.parse(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def scale_spec(text):
    """``0.8`` (every bone) or ``upper_arm=0.56,forearm=0.58,...`` -> a ratio or ``{segment: ratio}``."""
    try:
        if "=" not in text:
            out = float(text)
        else:
            out = {}
            for part in text.split(","):
                name, value = part.split("=")
                out[name.strip()] = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a ratio or SEGMENT=RATIO,... (e.g. upper_arm=0.56,forearm=0.58), found {text!r}") from None
    from mocap.retarget import check_scale

    try:
        check_scale(out)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None
    return out


def controls_spec(key):
    """An argparse type for the retarget control ``key`` (``mocap.retarget_settings``):
    ``NAME=VALUE,...`` -> ``{name: value}`` (numbers, modes, or on/off), checked."""
    flags = {"on": True, "true": True, "yes": True, "off": False, "false": False, "no": False}

    def parse(text):
        from mocap.retarget_settings import settings

        out = {}
        try:
            for part in text.split(","):
                name, value = (v.strip() for v in part.split("="))
                out[name] = (flags.get(value.lower(), value) if key == "plant_feet" else value if key == "chain_modes"
                             else finite_number(value))
        except (ValueError, argparse.ArgumentTypeError):
            raise argparse.ArgumentTypeError(f"expected NAME=VALUE,... (e.g. {EXAMPLES[key]}), found {shown(text)}") from None
        try:
            settings(**{key: out})
        except ValueError as e:
            raise argparse.ArgumentTypeError(str(e)) from None
        return out
    return parse


EXAMPLES = {"pelvis_scale": "horizontal=1,vertical=0.5", "chain_modes": "spine=one_to_one", "goal_blend": "left_hand=1",
            "plant_feet": "left_foot=off"}


def cmd_retarget(args):
    done = _run(ops.retarget, args, args.input, args.output, args.report)
    report = done.report
    worst = max(report["bone_direction_error_deg"].values())
    print(f"{args.output}: {done.n_frames} frames on {'the scaled skeleton' if args.scale else args.to} "
          f"(mappings {report['mapping']['source']} -> {report['mapping']['target']}, legs x{report['leg_ratio']:.3f})")
    print(f"  limb bones' world directions within {worst:.2g} degrees of the source's before contacts, "
          f"joints' world turns within {max(report['orientation_error_deg'].values(), default=0.0):.2g}")
    if report["at_rest"]:
        print(f"  no counterpart, left at rest: {', '.join(report['at_rest'])}")
    floor = report["floor"]
    print(f"  soles in the source's contacts at {floor['target']:.4g}, where the target should stand "
          f"{floor['target_capture']:.4g} (the source's floor {floor['source']:.4g} in its units; up {report['up']})")
    angles = report["joint_angle_difference_deg"]
    if angles:
        print(f"  {len(angles)} joints resting as their source's: local angles within {max(angles.values()):.2g} degrees")
    lit = report["literature"]
    src, out = lit["source"], lit["result"]
    print(f"  joint position error {lit['joint_position_error']['mean']:.2%} of the height (max "
          f"{lit['joint_position_error']['max']:.2%}), contact error {lit['contact_error']:.1%}; foot skating "
          f"{out['foot_skate_cm_s']:.3g} cm/s, {out['foot_skate_ratio']:.1%} skating (the source's {src['foot_skate_cm_s']:.3g}, "
          f"{src['foot_skate_ratio']:.1%}); below the floor {out['penetration_share']:.1%} of frames "
          f"(the source's {src['penetration_share']:.1%})")
    if "contacts" in report:
        _print_edit(report["contacts"], sys.stdout)
    print(f"  {report['frames_per_s']:,.0f} frames/s")


MAX_PIXELS = 3840 * 2160  # a picture drawn (4K UHD): 0.8 GB in all to draw it
def size_spec(text):
    """``WxH`` -> ``(W, H)``, each side 16 to 8192 pixels, ``MAX_PIXELS`` in all."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WxH in pixels, e.g. 640x480, found {text!r}") from None
    if not (16 <= w <= 8192 and 16 <= h <= 8192 and w * h <= MAX_PIXELS):
        raise argparse.ArgumentTypeError(f"expected WxH with sides of 16 to 8192 pixels and {MAX_PIXELS:,} pixels at most "
                                         f"(3840x2160), found {text!r}")
    return w, h


def floor_spec(text):
    """``--floor``: a finite height, or ``under`` (the body's lowest joints)."""
    return "under" if text == "under" else finite_number(text)


def _print_staged(script, report):
    """What ``render``, ``export`` and ``view`` say of the edit they show, as ``mocap edit`` says it."""
    if script:
        print(f"edited with {script} (mapping {report['mapping']}):")
        _print_edit(report, sys.stdout)


NO_DISPLAY = ("mocap view needs a display ({why}); without one, `mocap render IN.bvh -o frames/ --frames 0:100` "
              "draws the clip headless")


def cmd_view(args):
    needs("mocap view", "moderngl", "moderngl_window", "PIL", *(["trimesh"] if args.mesh else []))
    from mocap.viewer.window import run

    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise RuntimeError(NO_DISPLAY.format(why="DISPLAY is not set"))
    stage = ops.staged(args.input, args.script, args.map)
    _print_staged(stage.script, stage.report)
    try:
        run(stage.motion, stage.original if stage.script else None, stage.boxes, [(m, 0.3, (0.85, 0.1, 0.1)) for m in stage.markers],
            args.triangles, f"mocap view {args.input}", body=user_body(args.mesh, stage.motion), frame=args.frame,
            **room(stage.scene, args.floor))
    except Exception as e:
        if type(e).__name__ != "NoSuchDisplayException":  # pyglet's, when DISPLAY names no reachable screen
            raise
        raise RuntimeError(NO_DISPLAY.format(why=f"cannot open {os.environ.get('DISPLAY')!r}")) from None


def cmd_render(args):
    report = _run(ops.render, args, args.input, args.output).report
    _print_staged(report["script"], report["edit"])
    out, frames = Path(args.output), report["frames"]
    if report["kind"] == "video":
        print(f"{out}: {len(frames)} frames at {report['video_fps']:g} fps", end="")
    elif report["kind"] == "folder":
        print(f"{out}: {len(frames)} frames", end="")
    else:
        print(f"{out}: {'frame ' + str(frames[0]) if len(frames) == 1 else f'contact sheet of {len(frames)} frames'}", end="")
    print(f"; {report['triangles']} triangles at {report['fps']:.1f} fps ({report['renderer']}, {args.size[0]}x{args.size[1]})")


def cmd_export(args):
    """A clip (edited with --script) to glTF 2.0: skeleton, animation and the body skinned to it."""
    report = _run(ops.export, args, args.input, args.output).report
    _print_staged(report["script"], report["edit"])
    n = report["n_frames"]
    timing = f"{n} frames at {1 / report['frame_time']:g} fps" if n else "no frames (the skeleton at rest)"
    print(f"{args.output}: {timing}, {report['joints']} joints, a body of {report['triangles']} triangles skinned to them")


def point_spec(text):
    """``X,Y,Z`` -> a tuple of floats (any count; the scene checks how many it needs)."""
    import numpy as np

    try:
        values = tuple(float(v) for v in text.split(","))
        if not np.isfinite(values).all():
            raise ValueError
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers such as 1,2.5,-3, found {text!r}") from None
    return values


MESH_HELP = ("a character mesh (OBJ, glTF/GLB) instead of the generated body: a glTF skinned to joints named as the "
             "skeleton's is used as it is; any other is taken in the skeleton's rest pose and weighted by its distance to the bones")
SCENE_SECTIONS = ("floor", "light", "camera")  # what ``scene set`` changes besides objects


def cmd_scene(args):
    from dataclasses import asdict, replace

    import numpy as np

    from mocap.scene import Scene, load_scene, make, parse_scene, save_scene

    path = Path(args.scene)
    if args.action != "show":
        check_outputs({"SCENE": path}, {} if args.action != "new" else
                      {"--clip": args.clip and path.parent / args.clip, "--edits": args.edits and path.parent / args.edits})
    if args.action == "new":
        if path.exists() and not args.force:
            raise ValueError(f"{path} exists; --force to replace it")
        save_scene(Scene(floor=args.floor, clip=args.clip, edits=args.edits), path)
        print(f"{path}: a new scene")
        return
    scene = load_scene(path)
    if args.action == "show":
        data = scene.to_dict()
        print(json.dumps(data, indent=1) if args.json else "\n".join(
            [f"{path}: floor {scene.floor:g} (slope {scene.slope[0]:g}, {scene.slope[1]:g}), clip {scene.clip}, edits {scene.edits}"]
            + [f"  {type(o).__name__.lower()} {o.name}: " + ", ".join(f"{k} {v}" for k, v in asdict(o).items() if k != "name")
               for o in scene.objects]))
        return
    if args.action == "add":
        values = {k: v for k, v in (("min", args.min), ("max", args.max), ("center", args.center), ("radius", args.radius),
                                     ("at", args.at), ("color", args.color)) if v is not None}
        if any(o.name == args.name for o in scene.objects):
            raise ValueError(f"{path}: an object named {args.name!r} is there already (use set)")
        scene = scene.with_object(make(args.kind, f"{path}: {args.kind} {args.name}", {"name": args.name, **values}))
    elif args.action == "set":
        whole = args.name in SCENE_SECTIONS
        data = scene.to_dict() if whole else {k: v for k, v in asdict(scene.get(args.name)).items()}
        values = data.setdefault(args.name, {}) if whole else data
        for item in args.values:
            key, _, value = item.partition("=")
            try:
                values[{"min": "lo", "max": "hi"}.get(key, key)] = float(value) if "," not in value else list(point_spec(value))
            except (ValueError, argparse.ArgumentTypeError):
                raise ValueError(f"{path}: {item!r}: expected KEY=NUMBER or KEY=X,Y,Z") from None
        if whole:
            scene = replace(parse_scene(data, f"{path}: {args.name}"), source=scene.source)
        else:
            scene = scene.with_object(make(type(scene.get(args.name)).__name__.lower(), f"{path}: {args.name}", data))
    elif args.action == "move":
        obj = scene.get(args.name)
        if (args.by is None) == (args.to is None) or len(args.by or args.to) != 3:
            raise UsageError("move needs either --by DX,DY,DZ or --to X,Y,Z")
        delta = np.asarray(args.by) if args.by is not None else np.asarray(args.to) - obj.point("center")
        fields = {k: tuple(np.asarray(getattr(obj, k)) + delta) for k in ("lo", "hi", "center", "at") if k in obj.__dataclass_fields__}
        scene = scene.with_object(replace(obj, **fields))
    elif args.action == "rotate":
        obj = scene.get(args.name)
        if not hasattr(obj, "lo"):
            raise ValueError(f"{args.name!r} is a {type(obj).__name__.lower()}: only boxes turn")
        lo, hi = np.asarray(obj.lo, float), np.asarray(obj.hi, float)
        centre, half = (lo + hi) / 2, (hi - lo) / 2
        if args.quarter_turns % 2:
            half[[0, 2]] = half[[2, 0]]  # a quarter turn about the vertical swaps the footprint's sides
        scene = scene.with_object(replace(obj, lo=tuple(centre - half), hi=tuple(centre + half)))
    elif args.action == "remove":
        scene = scene.without(args.name)
    save_scene(scene, path)
    print(f"{path}: {args.action} {getattr(args, 'name', '')}".rstrip())


def cmd_trim(args):
    done = _run(ops.trim, args, args.input, args.output)
    print(f"{args.output}: frames [{done.report['start']}, {done.report['stop']}) of {args.input}, {done.n_frames} frames as read")


def cmd_resample(args):
    done = _run(ops.resample, args, args.input, args.output)
    how = "every source frame taken as read" if done.report["exact"] else "rotations slerped, positions linear"
    print(f"{args.output}: {done.n_frames} frames at {args.fps:g} fps (from {done.report['source_fps']:.6g} fps; {how})")


def cmd_mirror(args):
    done = _run(ops.mirror, args, args.input, args.output)
    print(f"{args.output}: {done.n_frames} frames mirrored, {len(done.report['pairs'])} left/right pairs swapped")


def cmd_root_motion(args):
    done = _run(ops.root_motion, args, args.input, args.output, args.path)
    r = done.report
    what = "a root bone carrying the path" if args.root_bone else "on the spot"
    print(f"{args.output}: {done.n_frames} frames, {what} (up {r['up']}; travel {r['travel']:.4g}, heading turn "
          f"{r['turn_deg']:.1f} degrees)" + (f"; path {args.path}" if args.path else ""))


def cmd_from_positions(args):
    done = _run(ops.from_positions, args, args.input, args.output)
    error = done.report["joint_error"]
    print(f"{args.output}: {done.n_frames} frames, {done.report['joints']} joints ({args.skeleton}); its joints within "
          f"{error['max']:.3g} of the positions (mean over frames of the farthest {error['mean']:.3g}, in their units)")


def cmd_warmup(args):
    report = ops.warmup().report
    print(f"kernels {'loaded' if report['loaded'] else 'compiled'} in {report['time_s']:.1f} s; cache {report['cache']}")


def cmd_demo(args):
    """The main job on the bundled clip (``mocap.ops.demo``)."""
    done = _run(ops.demo, args, args.file)
    report = done.report
    print(f"kernels ready in {report['kernels_s']:.1f} s")
    _print_summary(report["summary"], sys.stdout)
    print(f"  loaded in {report['load_s'] * 1e3:.1f} ms; FK + .npz of {report['positions']} in {report['fk_s'] * 1e3:.1f} ms")
    print(f"wrote {done.outputs[0]} and {done.outputs[1]} (round trip bit-identical)")
    if report["edit"] is not None:
        print(f"editing with {report['script']} (a hand reaching a point, feet planted):")
        _print_edited(done.outputs[3], done.n_frames, report["edit"])


def _reshape_paths(s):
    s.add_argument("input", metavar="IN.bvh")
    s.add_argument("-o", "--output", required=True, metavar="OUT.bvh")
    s.add_argument("--force", action="store_true", help="allow OUT to be IN")


def _reshaping(sub, name, options, text, description):
    """The parser of the toolkit's command ``name`` from IN.bvh to OUT.bvh, with its ``options``."""
    s = sub.add_parser(name, help=text, description=description)
    _reshape_paths(s)
    options(s)
    return s


def cmd_smooth(args):
    done = _run(ops.smooth, args, args.input, args.output)
    r = done.report
    print(f"{args.output}: {done.n_frames} frames, frames [{r['window'][0]}, {r['window'][1]}) smoothed at {r['cutoff_hz']:.3g} Hz "
          f"({r['method']}): {r['rotations']} rotations, {r['position_channels']} position channels")
    if r["feet"] is None:
        print("  no humanoid mapping: feet not planted")
    for foot, f in (r["feet"] or {}).items():
        again = f", planted again: {f['pivot_skate_after']:.3g}" if f["planted"] else ""
        print(f"  {foot}: {f['n_contact_frames']} contact frames; pivot skate {f['pivot_skate_source']:.3g} per s in the source, "
              f"{f['pivot_skate_filtered']:.3g} filtered{again}")


MEASURES = (("humanml3d_skating_ratio", "HumanML3D/GMD skating ratio", ""), ("kimodo_skating_ratio", "Kimodo skating ratio", ""),
            ("physdiff_skate_mm", "PhysDiff skate", " mm"), ("physdiff_penetrate_mm", "PhysDiff penetrate", " mm"),
            ("physdiff_float_mm", "PhysDiff float", " mm"), ("jitter", "jitter", " m/s^3"),
            ("joint_position_error", "joint position error", " of the height"), ("contact_error", "contact error", ""))


def cmd_measure(args):
    r = _run(ops.measure, args, args.input).report
    if args.json:
        print(json.dumps(r, indent=2))
        return
    print(f"{args.input}: frames [{r['window'][0]}, {r['window'][1]}) at {r['fps']:g} fps, up {r['up']}, "
          f"{r['metres_per_unit']:.4g} m per unit ({r['units']}); lowest joint {r['lowest_joint_m']:+.3f} m over the ground (height 0)")
    for key, name, unit in MEASURES:
        if key in r:
            print(f"  {name}: {r[key]:.4g}{unit}")


SMOOTH_CUTOFF = ("low-pass cutoff in Hz (default 6, the usual for gait kinematics, at most a fifth of the frame rate: "
                 "6 Hz at 30 fps and above, 4 Hz at 20 fps); below half the frame rate")
MEASURE_HELP = (
    "Foot skating, floor contact and jitter of a humanoid clip, each by its published definition, in metres and seconds "
    "(the file's scale detected from the body's height as `mocap info` does, unless --metres-per-unit; heights along the "
    "detected up axis over the file's ground, height 0; a reference pose in frame 0 left out). "
    "humanml3d_skating_ratio: GMD's calculate_skating_ratio (korrawe/guided-motion-diffusion, "
    "data_loaders/humanml/utils/metrics.py), at 20 fps as on HumanML3D (positions resampled): the share of frame pairs where a "
    "toe under 5 cm moves faster than 0.5 m/s across the ground, itself and over a 5-frame mean. "
    "kimodo_skating_ratio: Kimodo's FootSkateRatio (nv-tlabs/kimodo, kimodo/metrics/foot_skate.py), at the clip's rate: of the "
    "toe frames under 5 cm, the share moving faster than 0.2 m/s (3-D). "
    "physdiff_penetrate_mm, physdiff_float_mm, physdiff_skate_mm: PhysDiff's (Yuan et al. 2023) as CLoSD implements them "
    "(GuyTevet/CLoSD, closd/diffusion_planner/data_loaders/humanml/utils/metrics.py), at 20 fps: per frame the lowest joint's "
    "depth beyond 5 mm under the ground, its height beyond 5 mm over it, and its horizontal step while within 5 mm of it, "
    "means in mm. jitter: DNO's compute_jitter (korrawe/Diffusion-Noise-Optimization, data_loaders/humanml/utils/metrics.py), "
    "at the clip's rate: the mean third difference of joint positions times fps^3, m/s^3. With --against: "
    "joint_position_error, the mean over frames of the largest joint distance from the source's, a share of its height; "
    "contact_error, 1 less Kimodo's FootContactConsistency: the share of frames and ankle and toe points whose contacts (under "
    "0.15 m/s and 0.10 m, kimodo/motion_rep/feet.py) differ from the source's.")


def _smooth_options(s):
    s.add_argument("--cutoff", type=finite_number, metavar="HZ", help=SMOOTH_CUTOFF)
    s.add_argument("--one-euro", action="store_true", help="filter with the one-euro filter (Casiez et al. 2012; causal: it "
                                                           "lags a little where it smooths) instead of the zero-phase Butterworth")
    s.add_argument("--map", help="joint-name mapping: a TOML file or a shipped name (default: detected)")
    s.add_argument("--up", type=up_spec, help="the up axis: x, y or z, optionally signed (default: detected from the body)")


def _measure_options(s):
    s.add_argument("--against", metavar="SOURCE.bvh", help="also the joint position and contact errors against this clip "
                                                           "(the same skeleton, frames and rate)")
    s.add_argument("--metres-per-unit", type=finite_number, metavar="X",
                   help="the file's scale (default: detected from the body's height as mocap info does; a body in no usual "
                        "unit taken as 1.7 m tall)")


def _nan_option(s):
    s.add_argument("--allow-nan", action="store_true", help="keep NaN, infinite and out-of-range values (beyond +-1e12) as "
                                                             "read instead of refusing the file (convert writes them)")


def _fk_options(s):
    s.add_argument("--frames", type=frame_range, help="START:STOP (half-open), default all")
    _nan_option(s)


def _edit_options(s):
    s.add_argument("--script", help="edit script (.toml or .json); see --example")
    s.add_argument("--reach", action="append", type=reach_spec, metavar="EFFECTOR@START:STOP=X,Y,Z",
                   help="move a body point (left_wrist, right_wrist, left_ankle, right_ankle, head; or left_hand, right_hand, "
                        "left_foot, right_foot) or a joint to a world point over frames [START, STOP); repeatable")
    s.add_argument("--look-at", action="append", type=look_spec, metavar="START:STOP=X,Y,Z",
                   help="turn the neck and head to face a world point; repeatable")
    s.add_argument("--plant-feet", action="store_true", help="keep feet fixed during the capture's contacts")
    s.add_argument("--floor", type=finite_number, metavar="HEIGHT", help="with --plant-feet: put the ground at this height")
    s.add_argument("--map", help="joint-name mapping: a TOML file or a shipped name (default: detected)")
    s.add_argument("--up", type=up_spec, help="the up axis: x, y or z, optionally signed (default: detected from the body)")
    s.add_argument("--strict", action="store_true",
                   help="exit 1 (the file still written) when a target, contact or joint limit is not met")
    s.add_argument("--min-reached", type=share, metavar="SHARE",
                   help="exit 1 (the file still written) when a task reaches its target in fewer than SHARE of its frames")


def _retarget_options(s):
    s.add_argument("--to", metavar="TARGET.bvh", help="the skeleton to play the clip on (its first row gives any "
                                                         "position channels below the root)")
    s.add_argument("--scale", type=scale_spec, metavar="SPEC", help="a ratio for every bone, or SEGMENT=RATIO,... over "
                                                                     "upper_arm, forearm, thigh, shin, foot, pelvis, trunk, neck")
    s.add_argument("--map", help="the source's joint-name mapping (default: detected)")
    s.add_argument("--to-map", help="the target's joint-name mapping (default: detected)")
    s.add_argument("--no-plant-feet", action="store_true", help="leave the feet as the retargeting puts them")
    s.add_argument("--hands-from", type=int, metavar="FRAME", help="hold the hands where the source's were from FRAME on")
    s.add_argument("--settings", metavar="FILE", help="a TOML (or .json) file of the controls below; an option given "
                                                      "replaces the file's entry")
    s.add_argument("--pelvis-scale", type=controls_spec("pelvis_scale"), metavar="horizontal=H,vertical=V",
                   help="the pelvis's travel and its rise and fall, times the legs' ratio (default 1, 0 to 10)")
    s.add_argument("--chain-modes", type=controls_spec("chain_modes"), metavar="CHAIN=MODE,...",
                   help="how each chain's rotations transfer: spine, neck (default direction), left_arm, right_arm, "
                        "left_leg, right_leg (default interpolated) = one_to_one, interpolated or direction (spine, neck)")
    s.add_argument("--goal-blend", type=controls_spec("goal_blend"), metavar="EFFECTOR=SHARE,...",
                   help="IK goals for left_hand, right_hand, left_foot, right_foot: 0 the target's proportions (default), "
                        "1 the source's world positions (mapped as the pelvis's path)")
    s.add_argument("--plant-feet", type=controls_spec("plant_feet"), metavar="FOOT=on|off,...",
                   help="plant left_foot, right_foot in the source's contacts (default on)")


def _positions_options(s):
    s.add_argument("--skeleton", metavar="humanml3d|TEMPLATE.bvh",
                   help="the joints' layout: humanml3d (HumanML3D's 22 joints in its order, SMPL's parents; the default) or a "
                        "BVH whose joints, in its file order, the positions are of (its rest pose and channels are kept)")
    s.add_argument("--fps", type=finite_number, help="frames a second (default 20, HumanML3D's)")
    s.add_argument("--up", choices=["y", "z"], help="with humanml3d: the axis its rest pose stands along (default: the one the head rises along)")


def _render_options(s):
    s.add_argument("--frames", type=frame_range, help="START:STOP[:STEP] (half-open), default the first")
    s.add_argument("--size", type=size_spec, metavar="WxH",
                   help=f"each picture's pixels (default 640x480): sides 16 to 8192, {MAX_PIXELS:,} at most (3840x2160), "
                        f"even for .mp4; a contact sheet's frames {MAX_SHEET_PIXELS:,} at most in all")
    s.add_argument("--triangles", type=triangle_count,
                   help=f"the body mesh's triangle count (default 10000, at most {MAX_TRIANGLES})")
    s.add_argument("--script", "--edit", help="an edit script to apply and show (obstacles, targets)")
    s.add_argument("--map", help="joint-name mapping for the edit")
    s.add_argument("--bones", action="store_true", help="draw the skeleton over the body")
    s.add_argument("--mesh", help=MESH_HELP)
    s.add_argument("--floor", type=floor_spec, metavar="HEIGHT|under",
                   help="the floor's height (default: the scene's, else 0, the file's own ground), or under the body")


def _trim_options(s):
    s.add_argument("--frames", type=frame_range, required=True, metavar="A:B", help="the frames [A, B) kept (half-open; "
                                                                                   "an empty part: the start, the end)")


def _resample_options(s):
    s.add_argument("--fps", type=finite_number, required=True, metavar="F",
                   help="the new frame rate (a whole-number divisor of the source's takes its own frames)")


def _map_option(s):
    s.add_argument("--map", help="joint-name mapping: a TOML file or a shipped name (default: detected)")


def _root_motion_options(s):
    mode = s.add_mutually_exclusive_group(required=True)
    mode.add_argument("--root-bone", action="store_true", help="add a root joint on the floor under the hips carrying the "
                                                               "travel and the heading (every joint stays where it was)")
    mode.add_argument("--in-place", action="store_true", help="remove the travel and the heading turn: on the spot")
    _map_option(s)


OPERATIONS = {  # batch operations: (help, the options they share with the one-file command)
    "info": ("describe each clip (OUT_DIR/REL.json)", _nan_option),
    "fk": ("world poses of each clip (OUT_DIR/REL.npz)", _fk_options),
    "convert": ("normalised rewrite of each clip (OUT_DIR/REL.bvh)", _nan_option),
    "edit": ("edit each clip (OUT_DIR/REL.bvh and REL.report.json)", _edit_options),
    "retarget": ("play each clip on another skeleton (OUT_DIR/REL.bvh and REL.report.json)", _retarget_options),
    "render": ("a picture of each clip (OUT_DIR/REL.png)", _render_options),
    "trim": ("frames A:B of each clip (OUT_DIR/REL.bvh)", _trim_options),
    "resample": ("each clip at a new frame rate (OUT_DIR/REL.bvh)", _resample_options),
    "mirror": ("each clip mirrored (OUT_DIR/REL.bvh)", _map_option),
    "root-motion": ("each clip's root motion (OUT_DIR/REL.bvh and its path REL.path.npz)", _root_motion_options),
    "smooth": ("smooth each clip, feet kept planted (OUT_DIR/REL.bvh)", _smooth_options),
    "measure": ("foot skating, floor and jitter of each clip as papers define them (OUT_DIR/REL.json)", _measure_options),
    "from-positions": ("joint positions (.npy) to a BVH clip each (OUT_DIR/REL.bvh)", _positions_options),
}


def _batch_parser(sub):
    s = sub.add_parser("batch", help="run an operation over many clips, on all cores or a Dask cluster",
                       description="Run info, fk, convert, edit, retarget, render, trim, resample, mirror, root-motion, "
                                   "smooth, measure or from-positions over BVH files (.npy for from-positions), folders (searched "
                                   "recursively) and globs. Outputs keep the inputs' paths relative to what named them; "
                                   "OUT_DIR/manifest.jsonl records each input's status, times, headline figures or error.")
    operations = s.add_subparsers(dest="operation", required=True, metavar="OPERATION")
    for name, (text, options) in OPERATIONS.items():
        o = operations.add_parser(name, help=text, description=f"batch {name}: {text}")
        o.add_argument("inputs", nargs="+", metavar="INPUT", help="BVH files (.npy for from-positions), folders (recursive) or globs")
        o.add_argument("-o", "--out-dir", required=True, metavar="OUT_DIR")
        o.add_argument("--jobs", type=worker_count, metavar="N", help="local worker processes (default: one per core)")
        o.add_argument("--scheduler", metavar="ADDRESS", default=os.environ.get("DASK_SCHEDULER_ADDRESS"),
                       help="run on this Dask cluster (default: $DASK_SCHEDULER_ADDRESS, else locally)")
        o.add_argument("--resume", action="store_true", help="also redo inputs whose outputs the manifest has not recorded as done")
        o.add_argument("--overwrite", action="store_true", help="redo every input, replacing its outputs")
        o.add_argument("--fail-fast", action="store_true", help="stop at the first input that fails")
        if options:
            options(o)
        _runs(o, cmd_batch, ops.OPERATIONS[name])


def cmd_batch(args):
    from mocap.batch import batch

    options = {k: v for k, v in vars(args).items() if k not in BATCH_ARGS}
    rows = batch(args.operation, args.inputs, args.out_dir, jobs=args.jobs, scheduler=args.scheduler, resume=args.resume,
                 overwrite=args.overwrite, fail_fast=args.fail_fast, progress=sys.stderr.isatty(), **options)
    failed = [r for r in rows if r["status"] == "failed"]
    counts = {}
    for r in rows:
        counts[r["status"]] = counts.get(r["status"], 0) + 1
    ran = [r for r in rows if r["status"] not in ("skipped", "exists")]
    frames = sum(r.get("n_frames") or 0 for r in ran)
    busy = sum(r.get("time_s") or 0.0 for r in ran)
    print(f"{args.out_dir}: {len(rows)} inputs ({', '.join(f'{n} {k}' for k, n in counts.items())}); {frames:,} frames, "
          f"{busy:.1f} s of work; manifest {Path(args.out_dir) / 'manifest.jsonl'}")
    for r in failed[:10]:
        print(f"  failed: {r['input']}: {r['error']}", file=sys.stderr)
    return 1 if failed or any(r["status"] == "unmet" for r in rows) else 0


BATCH_ARGS = {"command", "operation", "inputs", "out_dir", "jobs", "scheduler", "resume", "overwrite", "fail_fast", "run", "debug"}


class _Version(argparse.Action):
    """``--version``: the installed version, looked up only when asked (``importlib.metadata``
    costs ``mocap --help`` a tenth of a second)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None):
        super().__init__(option_strings, dest, nargs=0, default=default, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        from importlib.metadata import PackageNotFoundError, version

        try:
            found = version("fabrik-mocap")
        except PackageNotFoundError:  # run from a checkout that was never installed
            found = "(not installed)"
        print(f"mocap (fabrik-mocap) {found}")
        parser.exit()


def _shown_clip(s, script_help):
    """The clip a picture or a glTF file is made of (view, export): IN.bvh or a scene, an edit
    script, its mapping, the body's triangles or mesh."""
    s.add_argument("input", metavar="IN.bvh|SCENE")
    s.add_argument("--script", "--edit", help=script_help)
    s.add_argument("--map", help="joint-name mapping for the edit")
    s.add_argument("--triangles", type=triangle_count)
    s.add_argument("--mesh", help=MESH_HELP)


def _picture_parsers(sub):
    """The commands that draw a clip or write it for other tools: render, view, export."""
    s = sub.add_parser("render", help="pictures of a clip (headless)",
                       description="Render frames of IN.bvh headless (EGL) with a floor, and with --script its edit, "
                                   "obstacles and target markers: one PNG, a contact sheet of several frames, or a folder.")
    s.add_argument("input", metavar="IN.bvh|SCENE", help="a clip, or a scene file (its clip, edits, objects, camera)")
    s.add_argument("-o", "--output", required=True, metavar="OUT.png|OUT.mp4|DIR/")
    _render_options(s)
    _runs(s, cmd_render, ops.render)

    s = sub.add_parser("view", help="play a clip in a window (the edited beside the original)",
                       description="A window: the edited body (with the scene and its targets) beside the captured one, "
                                   "labelled, the frame number and a scrub bar below. Space play/pause, arrows step, page up/down a "
                                   "second, up/down speed, O overlay, M body, K skeleton, R reset the camera, ? the keys; drag to orbit, "
                                   "shift-drag to pan, wheel to zoom, drag or click the bottom bar to scrub.")
    _shown_clip(s, "an edit script: the edited clip is shown beside the original")
    s.add_argument("--floor", type=floor_spec, metavar="HEIGHT|under", help="as render's")
    s.add_argument("--frame", type=int, metavar="N", help="open paused on frame N")
    _runs(s, cmd_view, ops.render)  # (its options are render's)

    s = sub.add_parser("export", help="a clip (or its edit) to glTF 2.0 for Blender, three.js, Unity, Unreal",
                       description="Write OUT.glb: the skeleton as a glTF skin, the animation sampled at every frame, the "
                                   "generated body (or --mesh) skinned to it; with --script, the edited clip.")
    _shown_clip(s, "an edit script to apply first")
    s.add_argument("-o", "--output", required=True, metavar="OUT.glb")
    _runs(s, cmd_export, ops.export)


def _scene_parser(sub):
    s = sub.add_parser("scene", help="create and change scene files",
                       description="Scenes (TOML or JSON by extension): floor, boxes, spheres, markers, camera, and the clip "
                                   "and edit script they show. Every change is validated; on error the file is unchanged.")
    acts = s.add_subparsers(dest="action", required=True, metavar="ACTION")
    a = acts.add_parser("new", help="a new scene file")
    a.add_argument("scene")
    a.add_argument("--clip", help="the BVH clip it shows (a path relative to the scene file)")
    a.add_argument("--edits", help="an edit script played on the clip")
    a.add_argument("--floor", type=finite_number, default=0.0, help="the floor's height")
    a.add_argument("--force", action="store_true", help="replace an existing file")
    a = acts.add_parser("add", help="add an object")
    a.add_argument("scene")
    a.add_argument("kind", choices=["box", "sphere", "marker"])
    a.add_argument("name")
    for flag in ("--min", "--max", "--center", "--at", "--color"):
        a.add_argument(flag, type=point_spec, metavar="X,Y,Z")
    a.add_argument("--radius", type=finite_number)
    a = acts.add_parser("set", help="change an object's values: KEY=VALUE (min, max, center, radius, at, color), or the "
                                    "floor's (height, slope=SX,SZ), the light's (direction) or the camera's (eye, target, "
                                    "fov_deg)")
    a.add_argument("scene")
    a.add_argument("name")
    a.add_argument("values", nargs="+", metavar="KEY=VALUE")
    a = acts.add_parser("move", help="move an object")
    a.add_argument("scene")
    a.add_argument("name")
    a.add_argument("--by", type=point_spec, metavar="DX,DY,DZ")
    a.add_argument("--to", type=point_spec, metavar="X,Y,Z", help="where its centre (or point) goes")
    a = acts.add_parser("rotate", help="turn a box about the vertical through its centre")
    a.add_argument("scene")
    a.add_argument("name")
    a.add_argument("--quarter-turns", type=int, default=1, help="how many quarter turns (boxes stay axis-aligned)")
    a = acts.add_parser("remove", help="remove an object")
    a.add_argument("scene")
    a.add_argument("name")
    a = acts.add_parser("show", help="print the scene")
    a.add_argument("scene")
    a.add_argument("--json", action="store_true")
    s.set_defaults(run=cmd_scene)


def _toolkit_parsers(sub):
    """The motion toolkit's commands: trim, resample, mirror, root-motion, from-positions."""
    s = _reshaping(sub, "trim", _trim_options, "frames A:B of a clip, as read",
                   "Keep the frames [A, B) (half-open), every channel value written as read.")
    _runs(s, cmd_trim, ops.trim)
    s = _reshaping(sub, "resample", _resample_options, "a clip at a new frame rate",
                   "Frames at the new rate inside the source's span (floor((N-1) x frame time x F) + 1): each joint's local "
                   "rotation slerped (continuous Euler written), positions linear; a rate that divides the source's by a "
                   "whole number takes its frames as read.")
    _runs(s, cmd_resample, ops.resample)
    s = _reshaping(sub, "mirror", _map_option, "left and right swapped, the motion reflected",
                   "Swap left and right (the humanoid mapping's roles, Left/Right, L/R, _l/_r name pairs) and reflect the "
                   "motion across the vertical plane through the root in frame 0 whose normal is the hips' left-right line "
                   "in frame 0. Mirroring twice gives back the clip.")
    _runs(s, cmd_mirror, ops.mirror)
    s = _reshaping(sub, "root-motion", _root_motion_options, "a root bone carrying the path, or the clip on the spot",
                   "The path on the floor under the hips (the floor: the feet's low level) and the heading (the hips' and "
                   "shoulders' left-right line across the ground, from frame 0's): carried by a new root joint "
                   "(--root-bone), or taken away (--in-place: over the origin, the floor at 0, facing as in frame 0); "
                   "--path writes it as .npz (positions (F, 3), headings (F, 4) w x y z, frame_time).")
    s.add_argument("--path", metavar="PATH.npz", help="write the path")
    _runs(s, cmd_root_motion, ops.root_motion)

    s = sub.add_parser("from-positions", help="joint positions (.npy, frames x joints x 3) to a BVH clip with rotations",
                       description="Joint positions to a BVH with rotations: bone lengths from the data (the median of each "
                                   "bone), twist from the skeleton's own side lines (hips, collars), every other joint turned "
                                   "the shortest way from its parent, so no bone spins about itself.")
    s.add_argument("input", metavar="IN.npy")
    s.add_argument("-o", "--output", required=True, metavar="OUT.bvh")
    _positions_options(s)
    _runs(s, cmd_from_positions, ops.from_positions)


def parser():
    p = argparse.ArgumentParser(prog="mocap", description="Edit motion capture (BVH) with FABRIK inverse kinematics.")
    p.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    p.add_argument("--version", action=_Version, help="show the version and exit")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    s = sub.add_parser("info", help="describe a BVH file", description="Joints, channels, frames, bounding box, warnings.")
    s.add_argument("file")
    s.add_argument("--json", action="store_true", help="print JSON")
    _nan_option(s)
    _runs(s, cmd_info, ops.info)

    s = sub.add_parser("fk", help="world positions and rotations to .npz",
                       description="Forward kinematics of every joint and End Site (End Sites named '<parent>{end}').")
    s.add_argument("file")
    s.add_argument("-o", "--output", required=True, help="output .npz")
    _fk_options(s)
    _runs(s, cmd_fk, ops.fk)

    s = sub.add_parser("convert", help="normalised rewrite of a BVH file", description="Read and write back (round trip).")
    s.add_argument("input")
    s.add_argument("output")
    s.add_argument("--force", action="store_true", help="allow OUTPUT to be INPUT")
    _nan_option(s)
    _runs(s, cmd_convert, ops.convert)

    s = sub.add_parser("edit", help="edit a clip: reach, plant feet (FABRIK)",
                       description="Apply an edit script and/or shorthand tasks; writes the edited BVH (same skeleton and "
                                   "channel orders) and optionally a JSON quality report. Frames are half-open START:STOP.")
    s.add_argument("input", nargs="?", metavar="IN.bvh")
    s.add_argument("-o", "--output", metavar="OUT.bvh")
    _edit_options(s)
    s.add_argument("--report", metavar="REPORT.json", help="write the quality report")
    s.add_argument("--plot", metavar="PLOT.png", help="draw the report: residuals, soles, speeds against the capture's")
    s.add_argument("--force", action="store_true", help="allow OUT to be IN")
    s.add_argument("--example", nargs="?", const="reach_and_plant", metavar="NAME",
                   help="print an example script and exit: reach_and_plant (default), left_hand_touch, both_hands, "
                        "foot_on_table (all for the bundled walk)")
    _runs(s, cmd_edit, ops.edit)

    s = sub.add_parser("plot", help="draw an edit's report",
                       description="Per frame: each reach's residual and each look-at's error, each planted foot's sole "
                                   "height captured and edited (the capture's contacts shaded), the fastest joints' speeds "
                                   "against the capture's; each task's window and eases shaded. The clips are those the "
                                   "report names (mocap edit --report writes their paths) unless --input and --edited give them.")
    s.add_argument("report", metavar="REPORT.json")
    s.add_argument("-o", "--output", required=True, metavar="PLOT.png")
    s.add_argument("--input", metavar="IN.bvh", help="the clip edited (default: the report's)")
    s.add_argument("--edited", metavar="OUT.bvh", help="the edited clip (default: the report's)")
    _runs(s, cmd_plot, ops.plot)

    s = sub.add_parser("retarget", help="play a clip on another skeleton",
                       description="Retarget IN.bvh onto a skeleton from TARGET.bvh, or onto a copy of its own with "
                                   "segments scaled; feet planted by IK. Every matched joint follows its source joint's whole orientation.")
    s.add_argument("input", metavar="IN.bvh")
    _retarget_options(s)
    s.add_argument("-o", "--output", required=True, metavar="OUT.bvh")
    s.add_argument("--report", metavar="REPORT.json")
    s.add_argument("--force", action="store_true", help="allow OUT to be IN")
    _runs(s, cmd_retarget, ops.retarget)

    s = sub.add_parser("smooth", help="filter jitter out of a clip, feet kept planted",
                       description="Low-pass every joint's rotation on the quaternion sphere (not its Euler angles) and the "
                                   "position channels (the root's path) with a zero-phase Butterworth filter (4th order, run "
                                   "forward and backward), or the one-euro filter; the heels and toes down before the filter "
                                   "are planted again after it where the filter made them skate more than the clip did (as edit --plant-feet "
                                   "plants). A reference pose in frame 0 is kept.")
    s.add_argument("input", metavar="IN.bvh")
    s.add_argument("-o", "--output", required=True, metavar="OUT.bvh")
    _smooth_options(s)
    s.add_argument("--force", action="store_true", help="allow OUT to be IN")
    _runs(s, cmd_smooth, ops.smooth)

    s = sub.add_parser("measure", help="foot skating, floor and jitter as papers define them", description=MEASURE_HELP)
    s.add_argument("input", metavar="IN.bvh")
    s.add_argument("--json", action="store_true", help="print JSON")
    _measure_options(s)
    _runs(s, cmd_measure, ops.measure)

    _picture_parsers(sub)
    _scene_parser(sub)
    _toolkit_parsers(sub)

    s = sub.add_parser("demo", help="the main job on the bundled CMU walk (or FILE)",
                       description="Load, summarise, FK, write .npz and a round-tripped .bvh into --out; on the bundled "
                                   "clip, also edit it with the example script (a hand reaching, feet planted) and write "
                                   "the edited .bvh and its report.")
    s.add_argument("file", nargs="?", help="a BVH file (default: the bundled CMU 12_01 walk)")
    s.add_argument("--out", help="output folder (default: out)")
    _runs(s, cmd_demo, ops.demo)

    s = sub.add_parser("warmup", help="compile the kernels now (once per machine; cluster workers run it first)",
                       description="Compile every kernel, or load it from the cache a compile on this machine left; "
                                   "prints where the cache is. The first command on a machine does this by itself.")
    s.set_defaults(run=cmd_warmup)

    _batch_parser(sub)
    _everywhere(p, "--debug", action="store_true", default=argparse.SUPPRESS, help="show tracebacks on errors")
    return p


def _runs(p, command, operation):
    """``p`` runs ``command``; the defaults of its options are ``operation``'s (``mocap.ops.options``),
    so the command line, the batch and Python callers share one set."""
    defaults = ops.options(operation)
    p.set_defaults(run=command, **{a.dest: defaults[a.dest] for a in p._actions if a.dest in defaults})


def _everywhere(p, *flags, **kw):
    """Add an option to every subcommand (and theirs) too, so ``mocap info F --debug`` works as
    ``mocap --debug info F`` does (``default=SUPPRESS`` leaves the top level's value alone)."""
    for action in p._subparsers._group_actions if p._subparsers else ():
        for sub in action.choices.values():
            sub.add_argument(*flags, **kw)
            _everywhere(sub, *flags, **kw)


def _signed_up(argv):
    """``argv`` with ``--up -z`` as ``--up=-z``, which argparse reads (it takes a lone ``-z`` for
    an option)."""
    out = []
    for a in argv:
        if out and out[-1] == "--up" and len(a) == 2 and a[0] == "-" and a[1] in "xyzXYZ":
            out[-1] = f"--up={a}"
        else:
            out.append(a)
    return out


def main(argv=None):
    p = parser()
    args = p.parse_args(_signed_up(sys.argv[1:] if argv is None else argv))
    from contextlib import nullcontext

    from mocap.first_run import ESTIMATE, compile_progress
    from mocap.kernels.jit import CACHE_DIR, compiled

    first = not compiled()
    if first:
        print(f"mocap: compiling the kernels for this machine, once ({ESTIMATE}); later runs, and every checkout "
              f"of this version, load them from {CACHE_DIR}", file=sys.stderr)
    with warnings.catch_warnings(record=True) as caught, compile_progress() if first else nullcontext():
        warnings.simplefilter("always")
        try:
            status = args.run(args) or 0  # a command returns 1 where it wrote its output but did not meet what was asked
        except UsageError as e:
            p.print_usage(sys.stderr)
            print(f"mocap: error: {e}", file=sys.stderr)
            status = 2
        except BrokenPipeError:  # `mocap info F | head`: the reader has gone, so has the rest of the output (before OSError)
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            status = 1
        except (OSError, ValueError, KeyError, RuntimeError, MemoryError) as e:  # (a BVHParseError is a ValueError)
            if args.debug:
                raise
            message = e.args[0] if isinstance(e, KeyError) and e.args else e
            if isinstance(e, OSError) and e.filename is not None and e.strerror and str(e).startswith("[Errno"):  # python's own
                message = f"{e.filename}: {e.strerror[0].lower()}{e.strerror[1:]}"
            print(f"mocap: error: {'out of memory: ' if isinstance(e, MemoryError) else ''}{one_line(message)}", file=sys.stderr)
            status = 1
        except KeyboardInterrupt:
            print("mocap: interrupted", file=sys.stderr)
            status = 130
        except Exception as e:  # a bug: still one line, and the way to the traceback
            if args.debug:
                raise
            print(f"mocap: internal error: {type(e).__name__}: {one_line(e)} (--debug shows where; please report it)",
                  file=sys.stderr)
            status = 1
        finally:
            for w in caught:
                print(f"mocap: warning: {one_line(w.message)}", file=sys.stderr)
    return status


if __name__ == "__main__":
    sys.exit(main())
