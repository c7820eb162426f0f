"""Operations that change a clip and report how well: ``edit`` and ``retarget``, each writing
the BVH and its JSON report as one."""

import json
import os

from mocap.files import atomic_path, check_outputs, write_file
from mocap.ops.result import Result, UsageError, check_suffix, mapping_file


def edit(input, output, report=None, plot=None, *, script=None, reach=None, look_at=None, plant_feet=False, floor=None, map=None,
         up=None, strict=False, min_reached=None, force=False):
    """Edit the BVH ``input`` into ``output`` (same skeleton and channel orders), and write the
    quality report (``mocap.edit.edit``'s, with the clips' absolute paths as ``files``) as JSON
    to ``report`` if given, and its picture (``mocap.ops.plotting.plot``) to the PNG ``plot``.

    script: an edit script (.toml or .json, ``mocap.edit.script``). reach: ``[(effector, start,
    stop, (x, y, z))]``, each a ``Reach`` over frames ``[start, stop)``; look_at: ``[(start, stop,
    (x, y, z))]``, each a ``LookAt``; plant_feet: a ``PlantFeet``, on a floor at height ``floor``
    if given. map: a joint-name mapping (a TOML file or a shipped name; default: detected). up:
    the up axis (``Up``; default: detected). strict: ``met`` is False where a target, contact or
    joint limit is not met; min_reached: where a task reaches its target in fewer than this share
    of its frames. force: let ``output`` be ``input``.
    """
    from mocap.bvh_stream import load
    from mocap.edit import LookAt, PlantFeet, Reach
    from mocap.edit import edit as edit_clip
    from mocap.edit import script as edit_script

    reach, look_at = list(reach or []), list(look_at or [])
    if floor is not None and not plant_feet:
        raise UsageError("--floor goes with --plant-feet")
    check_outputs({"-o": output, "--report": report, "--plot": plot}, {"IN.bvh": input, "--script": script,
                                                                    "--map": mapping_file(map)}, force)
    check_suffix(output, (".bvh",), "-o")
    check_suffix(report, (".json",), "--report")
    check_suffix(plot, (".png",), "--plot")
    motion = load(input)
    tasks, obstacles = edit_script.load(script, motion.n_frames) if script else ([], [])
    for effector, start, stop, _ in reach + [("head", *look) for look in look_at]:
        if not 0 <= start < stop <= motion.n_frames:
            raise ValueError(f"{effector}@{start}:{stop}: frames must satisfy 0 <= START < STOP <= {motion.n_frames}")
    tasks += [Reach(effector, xyz, start, stop) for effector, start, stop, xyz in reach]
    tasks += [LookAt(xyz, start, stop) for start, stop, xyz in look_at]
    if plant_feet:
        tasks.append(PlantFeet(floor=floor))
    if not tasks:
        raise UsageError("nothing to do: give --script, --reach, --look-at or --plant-feet")
    edited, quality = edit_clip(motion, tasks, obstacles=obstacles, mapping=map, up=up)
    quality["files"] = {"input": os.path.abspath(input), "output": os.path.abspath(output)}
    save_with_report(edited, output, report, quality, force)
    if plot is not None:
        from mocap.ops.plotting import draw

        draw(_plain(quality), motion, edited, plot)
    short = [t for t in quality["tasks"] if t["reached"] < (1.0 if strict else min_reached or 0.0)]
    headline = {"unmet": len(quality["unmet"]), "reached": min((t["reached"] for t in quality["tasks"]), default=1.0),
                "n_edited_frames": quality.get("n_edited_frames"), "frames_per_s": quality.get("frames_per_s")}  # (none by joints)
    return Result(_written(output, report, plot), edited.n_frames, quality, _plain(headline),
                  met=not ((strict and quality["unmet"]) or short))


def retarget(input, output, report=None, *, to=None, scale=None, map=None, to_map=None, no_plant_feet=False, hands_from=None,
             settings=None, pelvis_scale=None, chain_modes=None, goal_blend=None, plant_feet=None, force=False):
    """Play the BVH ``input`` on another skeleton into ``output``, and write the report
    (``mocap.retarget.retarget``'s) as JSON to ``report`` if given.

    to: a BVH file whose skeleton it plays on; or scale: its own skeleton with segments scaled
    (a ratio, or ``{segment: ratio}``: ``mocap.retarget.scaled``), one of the two. map, to_map:
    the source's and the target's joint-name mappings (default: detected). no_plant_feet: leave
    the feet as retargeting puts them. hands_from: hold the hands where the source's were from
    this frame on. settings: a settings file (TOML, or JSON) of the controls pelvis_scale,
    chain_modes, goal_blend and plant_feet (``mocap.retarget_settings``); each given here
    replaces the file's, entry by entry. force: let ``output`` be ``input``.
    """
    from mocap.bvh_stream import load
    from mocap.retarget import retarget as retarget_clip
    from mocap.retarget import scaled
    from mocap import retarget_settings

    if (to is None) == (scale is None):
        raise UsageError("give either --to TARGET.bvh or --scale ...")
    check_outputs({"-o": output, "--report": report}, {"IN.bvh": input, "--to": to, "--map": mapping_file(map),
                                                       "--to-map": mapping_file(to_map), "--settings": settings}, force)
    check_suffix(output, (".bvh",), "-o")
    check_suffix(report, (".json",), "--report")
    controls = retarget_settings.merged(retarget_settings.read(settings) if settings else {},
                                        {"pelvis_scale": pelvis_scale, "chain_modes": chain_modes, "goal_blend": goal_blend,
                                         "plant_feet": False if no_plant_feet else plant_feet})
    retarget_settings.settings(**controls)  # (refused before the clips are read)
    source = load(input)
    target = load(to) if to else scaled(source, scale, map)
    out, quality = retarget_clip(source, target, mapping=map, target_mapping=to_map, hands_from=hands_from, **controls)
    save_with_report(out, output, report, quality, force)
    headline = {"leg_ratio": quality["leg_ratio"], "floor": quality["floor"],
                "orientation_error_deg": max(quality["orientation_error_deg"].values(), default=0.0)}
    return Result(_written(output, report), out.n_frames, quality, _plain(headline))


def save_with_report(motion, output, report_path, report, force=False):
    """Write the BVH and its JSON report (``report_path`` None: none) as one: the report goes to
    its temporary file first and is renamed after the BVH is in place, so a failure writing
    either (a full disk) leaves neither."""
    from mocap.bvh_writer import save
    from mocap.edit.report import to_json

    if report_path is None:
        save(motion, output, overwrite_input=bool(force))
        return
    text = to_json(report).encode()
    with atomic_path(report_path) as tmp:
        write_file(tmp, lambda f: f.write(text))
        save(motion, output, overwrite_input=bool(force))


def _written(*paths):
    """The paths given (None: not written) as a ``Result``'s outputs."""
    return tuple(str(p) for p in paths if p is not None)


def _plain(figures):
    """``figures`` as the JSON report holds them: plain numbers, lists and dicts."""
    from mocap.edit.report import to_json

    return json.loads(to_json(figures))
