"""Batch inputs: BVH files, folders (searched recursively) and globs, each with the path its
outputs keep under the output folder."""

import glob
import os
from pathlib import Path, PurePosixPath

SUFFIXES = {"info": [".json"], "fk": [".npz"], "convert": [".bvh"], "edit": [".bvh", ".report.json"],
            "retarget": [".bvh", ".report.json"], "render": [".png"]}


def expand(inputs, out_dir):
    """``[(input Path, relative PurePosixPath)]`` of every ``.bvh`` file ``inputs`` names, in
    order: a file keeps its name, a folder's files their paths under it, a glob's matches their
    paths under its fixed leading folders. Files under ``out_dir`` are left out (a batch's own
    outputs are not its inputs). ``ValueError`` for a name that matches nothing, or for two
    inputs that would write the same outputs."""
    out_dir = Path(out_dir).resolve()
    found, seen = [], {}
    for name in inputs:
        if glob.has_magic(name):
            base = Path(*[p for p in Path(name).parts[:next(i for i, p in enumerate(Path(name).parts) if glob.has_magic(p))]])
            matches = [Path(m) for m in sorted(glob.glob(name, recursive=True)) if m.lower().endswith(".bvh")]
            pairs = [(m, m.relative_to(base)) for m in matches if Path(m).is_file()]
        elif Path(name).is_dir():
            pairs = [(p, p.relative_to(name)) for p in sorted(Path(name).rglob("*")) if p.suffix.lower() == ".bvh" and p.is_file()]
        elif Path(name).is_file():
            pairs = [(Path(name), Path(Path(name).name))]
        else:
            raise ValueError(f"no such file or folder: {name}")
        pairs = [(p, r) for p, r in pairs if not p.resolve().is_relative_to(out_dir)]
        if not pairs:
            raise ValueError(f"no .bvh files in {name}")
        for path, rel in pairs:
            rel = PurePosixPath(rel.as_posix())
            key = str(rel.with_suffix("")).lower()
            if key in seen and os.path.realpath(seen[key]) != os.path.realpath(path):
                raise ValueError(f"{seen[key]} and {path} would both write {rel.with_suffix('')}.*")
            if key not in seen:
                seen[key] = path
                found.append((path, rel))
    return found


def outputs(operation, out_dir, rel):
    """The output paths of one input (``rel``: its relative path) under ``out_dir``."""
    stem = Path(out_dir) / rel.with_suffix("")
    return [stem.with_name(stem.name + suffix) for suffix in SUFFIXES[operation]]
