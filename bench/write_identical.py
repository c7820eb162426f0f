"""The written files byte-compared with another revision's: ``python -m bench.write_identical [REV]``.

``mocap convert`` of every clip (bundled, ``tests/data/``, ``../shared/data/bvh`` when present), ``mocap
edit --plant-feet`` of four, the README's example edit script and two retargets, each run with this
checkout and with ``REV`` (default: ``reference.WRITE_BEFORE``, main before the writer's eight-digit
fast path; ``ba6a639``, main before the writer's kernel, no longer runs today's example edit script);
prints a line each.
"""

import filecmp
import subprocess
import sys
import tempfile
from pathlib import Path

from bench.reference import ROOT, WRITE_BEFORE, export
RUN = ("import sys; sys.path.insert(0, sys.argv[1]); import mocap; assert mocap.__file__.startswith(sys.argv[1]); "
       "from mocap.cli import main; sys.exit(main(sys.argv[2:]))")
SHARED = ROOT.parent / "shared" / "data" / "bvh"
WALK = ROOT / "mocap" / "data" / "cmu_12_01_walk.bvh"
PYMO = ROOT / "tests" / "data" / "pymo_av-8walk-meredith-hvha-rep1.bvh"


def jobs(example):
    clips = sorted({p.name: p for p in [WALK, *(ROOT / "tests" / "data").glob("*.bvh"), *SHARED.glob("*.bvh")]}.values())
    out = [("convert", c, ["convert", str(c)]) for c in clips]
    out += [("edit --plant-feet", c, ["edit", str(c), "--plant-feet"]) for c in clips
            if c.stem in ("cmu_12_01_walk", "bandai1_walk_normal_001", "pybvh_test3_fingers", "xia-cmuskel_neutral_01_walk")]
    out += [("edit --script example", WALK, ["edit", str(WALK), "--script", str(example)]),
            ("retarget --to pymo", WALK, ["retarget", str(WALK), "--to", str(PYMO)])]
    if (SHARED / "bandai1_walk_normal_001.bvh").exists():
        xia = SHARED / "xia-cmuskel_neutral_01_walk.bvh"
        out.append(("retarget --to bandai1", xia, ["retarget", str(xia), "--to", str(SHARED / "bandai1_walk_normal_001.bvh")]))
    return out


def main(rev=WRITE_BEFORE):
    tmp = Path(tempfile.mkdtemp())
    example = tmp / "example.toml"
    example.write_text(subprocess.run([sys.executable, "-c", RUN, str(ROOT), "edit", "--example"], capture_output=True, text=True,
                                      check=True).stdout)
    todo = jobs(example)
    same = 0
    for what, clip, args in todo:
        outs = [tmp / f"{tag}-{len(list(tmp.iterdir()))}.bvh" for tag in ("before", "now")]
        for root, out in zip((export(rev), str(ROOT)), outs):
            subprocess.run([sys.executable, "-c", RUN, root, *args, *([str(out)] if args[0] == "convert" else ["-o", str(out)])],
                           capture_output=True, check=True)
        ok = filecmp.cmp(*outs, shallow=False)
        same += ok
        print(f"{what:22s} {clip.stem:40s} {outs[1].stat().st_size:>10,d} bytes  {'identical' if ok else 'DIFFERENT'}", flush=True)
    print(f"{same} of {len(todo)} files byte-identical to {rev}'s")
    return same == len(todo)


if __name__ == "__main__":
    sys.exit(0 if main(*sys.argv[1:]) else 1)
