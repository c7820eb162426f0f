"""The edit's results compared with another revision's: ``python -m bench.edit_identical [REV]``.

Every humanoid clip (bundled, ``tests/data/``, ``../shared/data/bvh`` when present) edited by
``edit_side_by_side.plant_and_reach`` and issue 24's eight scenarios (``tests/natural_scenarios.py``)
with their windows centred and at 0.33 and 0.67 of the clip, each run with this checkout and with
``REV`` (default ``HEAD``: what the uncommitted change does), in a process each; compares the
written channels and the report (less its timings; its arrays as lists, every digit) by SHA-256. An edit that differs is compared
value by value: the largest channel difference (the channels' own units: degrees, the skeleton's
units), and the report's leaves that changed (counts, flags and texts exactly; numbers past 1e-9
relative). What a speed change must leave as it was (issue 28: reports and channels equal); a
kernel that sums in another order may move the last bits only ("close": channels within
``CLOSE`` and no report leaf changed).
"""

import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from bench.reference import ROOT, export

SHARED = ROOT.parent / "shared" / "data" / "bvh"
CLOSE = 1e-9  # channel units: issue 28's "edit reports and channels equal to 1e-9"
RUN = r"""
import hashlib, json, os, sys, warnings
root, out, clips = sys.argv[1], sys.argv[2], sys.argv[3:]
sys.path[:0] = [root, root + "/tests", root + "/bench"]
warnings.simplefilter("ignore")
import numpy as np
import mocap
assert mocap.__file__.startswith(root), mocap.__file__
import motion_measures as mm, natural_scenarios as ns
from conftest import load_quiet
from edit_side_by_side import plant_and_reach
from mocap.edit import edit
digests = {}
for path in clips:
    try:
        src = mm.Clip(load_quiet(path))
        cases = {"plant_and_reach": (plant_and_reach(src.motion), [])}
        for at in (None, 0.33, 0.67):
            centre = None if at is None else int(round(at * len(src.positions)))
            cases.update({f"{k}@{at or 'centre'}": (list(v.tasks), list(v.obstacles)) for k, v in ns.scenarios(src, centre).items()})
    except KeyError:  # (no humanoid body)
        continue
    for name, (tasks, obstacles) in cases.items():
        try:
            edited, report = edit(src.motion, tasks, obstacles=obstacles)
        except (ValueError, RuntimeError) as e:
            digests[f"{path}/{name}"] = repr(e)
            continue
        report = json.loads(json.dumps({k: v for k, v in report.items() if k not in ("time_s", "frames_per_s")},
                                       sort_keys=True, default=lambda a: a.tolist() if hasattr(a, "tolist") else str(a)))
        key, stem = f"{path}/{name}", os.path.join(os.path.dirname(out), str(len(digests)))
        np.save(stem + ".npy", edited.channels)
        json.dump(report, open(stem + ".json", "w"))
        digests[key] = [hashlib.sha256(np.ascontiguousarray(edited.channels).tobytes()).hexdigest(),
                        hashlib.sha256(json.dumps(report, sort_keys=True).encode()).hexdigest(), stem]
json.dump(digests, open(out, "w"))
"""


def clips():
    found = [ROOT / "mocap" / "data" / "cmu_12_01_walk.bvh", *(ROOT / "tests" / "data").glob("*.bvh"), *SHARED.glob("*.bvh")]
    return [str(p) for p in sorted({p.name: p for p in found}.values())]


def digests(root, paths, tmp):
    """{clip/edit: [channels' SHA-256, report's SHA-256, the saved results' stem in ``tmp``] or the
    error} with the mocap at ``root``."""
    out = Path(tmp) / "digests.json"
    subprocess.run([sys.executable, "-c", RUN, root, str(out), *paths], check=True, cwd=tmp)
    return json.loads(out.read_text())


def leaves(report, at=""):
    """{path: value} of a report's JSON leaves."""
    items = report.items() if isinstance(report, dict) else enumerate(report) if isinstance(report, list) else None
    if items is None:
        return {at: report}
    return {k: v for key, value in items for k, v in leaves(value, f"{at}/{key}").items()}


def changed(before, now):
    """The report leaves that differ: counts, flags and texts exactly, other numbers past 1e-9 relative."""
    a, b = leaves(before), leaves(now)
    def same(x, y):
        if isinstance(x, float) and isinstance(y, (int, float)) and not isinstance(y, bool):
            return math.isclose(x, y, rel_tol=1e-9, abs_tol=1e-12) or (math.isnan(x) and math.isnan(y))
        return x == y and type(x) is type(y)
    return sorted(k for k in a.keys() | b.keys() if k not in a or k not in b or not same(a[k], b[k]))


def compare(before, now):
    """(the largest channel difference, the report leaves changed) of two saved results."""
    if isinstance(before, str) or isinstance(now, str):
        return math.inf, ["(error)"] if before != now else []
    x, y = np.load(before[2] + ".npy"), np.load(now[2] + ".npy")
    gap = float(np.abs(x - y).max(initial=0.0)) if x.shape == y.shape else math.inf
    return gap, changed(json.loads(Path(before[2] + ".json").read_text()), json.loads(Path(now[2] + ".json").read_text()))


def main(rev="HEAD"):
    paths = clips()
    with tempfile.TemporaryDirectory() as a, tempfile.TemporaryDirectory() as b:
        before, now = digests(export(rev), paths, a), digests(str(ROOT), paths, b)
        identical = close = 0
        for key in sorted(before.keys() | now.keys()):
            if key in before and key in now and before[key][:2] == now[key][:2]:
                identical += 1
                continue
            gap, leaves_changed = compare(before[key], now[key]) if key in before and key in now else (math.inf, ["(missing)"])
            if gap <= CLOSE and not leaves_changed:
                close += 1
                print(f"close {key}: channels within {gap:.2g}")
            else:
                print(f"DIFFERENT {key}: channels by {gap:.3g}; report: {', '.join(leaves_changed[:6]) or 'same'}"
                      f"{' ...' * (len(leaves_changed) > 6)}")
    total = len(before.keys() | now.keys())
    print(f"{identical} of {total} edits identical to {rev}'s (channels and report), {close} close (channels within "
          f"{CLOSE:g}, report leaves equal to 1e-9)")
    return identical + close == total


if __name__ == "__main__":
    sys.exit(0 if main(*sys.argv[1:]) else 1)
