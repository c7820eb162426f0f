"""The edit's results compared with another revision's: ``python -m bench.edit_identical [REV]``.

Every humanoid clip (bundled, ``tests/data/``, ``../shared/data/bvh`` when present) edited by
``edit_side_by_side.plant_and_reach`` and issue 24's eight scenarios (``tests/natural_scenarios.py``)
with their windows centred and at 0.33 and 0.67 of the clip, each run with this checkout and with
``REV`` (default ``HEAD``: what the uncommitted change does), in a process each; compares the
written channels and the report (less its timings) by SHA-256 and prints the edits that differ. What
a speed change must leave as it was (issue 28: reports and channels equal).
"""

import json
import subprocess
import sys
import tempfile
from pathlib import Path

from bench.reference import ROOT, export

SHARED = ROOT.parent / "shared" / "data" / "bvh"
RUN = r"""
import hashlib, json, sys, warnings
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
        report = {k: v for k, v in report.items() if k not in ("time_s", "frames_per_s")}
        digests[f"{path}/{name}"] = [hashlib.sha256(np.ascontiguousarray(edited.channels).tobytes()).hexdigest(),
                                     hashlib.sha256(json.dumps(report, sort_keys=True, default=str).encode()).hexdigest()]
json.dump(digests, open(out, "w"))
"""


def clips():
    found = [ROOT / "mocap" / "data" / "cmu_12_01_walk.bvh", *(ROOT / "tests" / "data").glob("*.bvh"), *SHARED.glob("*.bvh")]
    return [str(p) for p in sorted({p.name: p for p in found}.values())]


def digests(root, paths):
    """{clip/edit: [channels' SHA-256, report's SHA-256] or the error} with the mocap at ``root``."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "digests.json"
        subprocess.run([sys.executable, "-c", RUN, root, str(out), *paths], check=True, cwd=tmp)
        return json.loads(out.read_text())


def main(rev="HEAD"):
    paths = clips()
    before, now = digests(export(rev), paths), digests(str(ROOT), paths)
    differ = sorted(k for k in before.keys() | now.keys() if before.get(k) != now.get(k))
    for key in differ:
        print(f"DIFFERENT {key}")
    print(f"{len(now) - len(differ)} of {len(now)} edits identical to {rev}'s (channels and report)")
    return not differ


if __name__ == "__main__":
    sys.exit(0 if main(*sys.argv[1:]) else 1)
