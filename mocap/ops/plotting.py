"""``plot``: an edit's report as a picture (``mocap plot REPORT.json``, ``mocap edit --plot``);
``series``, what it draws, computed from the report and the two clips (``mocap.viewer.report_plot``
draws it)."""

import json

from mocap.files import atomic_write, check_outputs, open_input
from mocap.ops.result import Result, UsageError, check_suffix

FASTEST = 3  # joints whose speeds are drawn: those the report finds fastest


def plot(report, output, *, input=None, edited=None):
    """Draw the edit report ``report`` (a JSON file ``mocap edit --report`` wrote) to the PNG
    ``output``: per frame, each reach's residual and each look-at's error, the height of each
    planted foot's lowest point (joint or End Site) captured and edited with the capture's contacts shaded, and
    the fastest joints' speeds against the capture's, each task's window and eases shaded. The
    clips are the report's ``files`` (``input``, ``output``) unless ``input`` and ``edited`` name
    them. The report: ``{"panels"}``, the panels' titles."""
    from mocap.bvh_stream import load

    check_outputs({"-o": output}, {"REPORT.json": report, "--input": input, "--edited": edited})
    check_suffix(output, (".png",), "-o")
    with open_input(report) as f:
        try:
            data = json.loads(f.read())
        except (UnicodeDecodeError, json.JSONDecodeError) as e:
            raise ValueError(f"{report}: not a JSON edit report ({e})") from None
    if not isinstance(data, dict) or not isinstance(data.get("tasks"), list):
        raise ValueError(f"{report}: not an edit report (mocap edit --report writes one)")
    files = data.get("files") or {}
    if (input or files.get("input")) is None or (edited or files.get("output")) is None:
        raise UsageError(f"{report} does not name its clips: give --input and --edited")
    source, result = load(input or files["input"]), load(edited or files["output"])
    if source.n_frames != data.get("n_frames") or result.n_frames != source.n_frames:
        raise ValueError(f"{report}: the report has {data.get('n_frames')} frames, the clips {source.n_frames} and "
                         f"{result.n_frames}: not the clips it reports on")
    return draw(data, source, result, output)


def draw(report, source, edited, output):
    """Write the picture of ``report`` (a dict) on the clips ``source`` and ``edited`` to ``output``."""
    from mocap.viewer.report_plot import figure, panels

    s = series(report, source, edited)
    png = figure(s)
    atomic_write(output, lambda f: f.write(png))
    return Result((str(output),), source.n_frames, {"panels": panels(s)}, {})


def series(report, source, edited):
    """What ``mocap.viewer.report_plot.figure`` draws: ``time`` (F,) seconds; ``windows``
    ``[(start, stop, ease_in, ease_out)]`` frames of the reaches and look-ats (each a task's
    ``window`` and ``eases``); ``reaches``
    ``[(label, frames (N,), residual (N,) of the leg)]``; ``looks`` ``[(label, frames, error
    degrees)]``; ``feet`` ``{foot: (captured (F,), edited (F,) heights of the leg of the foot's
    lowest point, contacts [[start, stop)])}``; ``speeds`` ``[(point, captured (F-1,), edited (F-1,) degrees
    per second)]`` of the ``FASTEST`` joints by the report's peak speeds."""
    import numpy as np

    from mocap.up_axis import Up

    n, leg = source.n_frames, report["leg_length"]
    out = {"time": np.arange(n) * source.frame_time, "windows": [], "reaches": [], "looks": [], "feet": {}, "speeds": []}
    up = Up.parse(report["up"])
    sk = source.skeleton
    heights = [up.height(m.fk(only="positions").positions) for m in (source, edited)] if any("feet" in t for t in report["tasks"]) else None
    for task in report["tasks"]:
        start, stop = task["window"]
        frames = np.arange(start, stop)
        if "eases" in task:
            out["windows"].append((start, stop, *task["eases"]))
        if task["type"] == "Reach":
            out["reaches"].append((task["effector"], frames, np.asarray(task["residual"]) / leg))
        elif task["type"] == "LookAt":
            out["looks"].append(("head", frames, np.asarray(task["angle_error_deg"])))
        elif "feet" in task:
            for foot, entry in task["feet"].items():
                points = np.flatnonzero(sk.subtrees[sk.index(entry["joint"])])
                out["feet"][foot] = (*(h[:, points].min(1) / leg for h in heights), entry["contacts"])
    fastest = sorted(report.get("continuity", {}).items(), key=lambda kv: -kv[1]["peak_speed_deg_s"])[:FASTEST]
    if fastest:
        turns = [_turn_speeds(m) for m in (source, edited)]
        out["speeds"] = [(name, *(t[:, sk.index(entry["joint"])] for t in turns)) for name, entry in fastest]
    return out


def _turn_speeds(motion):
    """(F - 1, J) each joint's turn in its parent's frame from one frame to the next, degrees per second."""
    import numpy as np

    q = motion.local_rotations
    dot = np.abs(np.einsum("fjk,fjk->fj", q[1:], q[:-1])).clip(0.0, 1.0)
    return np.degrees(2.0 * np.arccos(dot)) / motion.frame_time
