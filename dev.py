#!/usr/bin/env python3
"""Set up and run, with nothing but Python 3.11+ and pip: ``python3 dev.py demo|test [args...]``.

Creates ``.venv`` beside this file on first use (and reinstalls when pyproject.toml changes);
``DEV_VENV=.venv-3.13 python3.13 dev.py test`` keeps another interpreter's environment apart.
- ``demo``: install fabrik-mocap and run the main job on the bundled CMU walk (``mocap demo``);
- ``test``: install it with the dev extras and run the whole test suite (``pytest``);
- ``bench``: install the bench extras (peers included) and run ``python -m bench``.
Extra arguments go to the command run.
"""

import hashlib
import os
import subprocess
import sys
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parent
VENV = ROOT / os.environ.get("DEV_VENV", ".venv")
BIN = VENV / ("Scripts" if os.name == "nt" else "bin")
EXTRAS = {"demo": "", "test": "[dev]", "bench": "[dev,bench]"}


def ensure_env(extras):
    if not (BIN / "python").exists():
        print(f"creating {VENV}", flush=True)
        venv.create(VENV, with_pip=True)
    stamp = hashlib.sha256((ROOT / "pyproject.toml").read_bytes() + extras.encode()).hexdigest()[:16]
    marker = VENV / f".installed-{stamp}"
    if not marker.exists():
        print(f"installing fabrik-mocap{extras} into {VENV} (pip says only errors)", flush=True)
        subprocess.run([BIN / "python", "-m", "pip", "install", "-qq", "--upgrade", "pip"], check=True)
        subprocess.run([BIN / "python", "-m", "pip", "install", "-qq", "-e", f".{extras}"], cwd=ROOT, check=True)
        marker.touch()


def main(argv):
    if not argv or argv[0] not in EXTRAS:
        sys.exit(f"usage: python3 {Path(__file__).name} {{{'|'.join(EXTRAS)}}} [args...]")
    task, rest = argv[0], argv[1:]
    ensure_env(EXTRAS[task])
    if task == "demo":
        cmd = [BIN / "mocap", "demo", *rest]
    elif task == "test":
        cmd = [BIN / "python", "-m", "pytest", "-q", *rest]
    else:
        cmd = [BIN / "python", "-m", "bench", *rest]
    # the demo's paths are the user's (run where they typed it); tests and benches run in the checkout
    sys.exit(subprocess.run(cmd, cwd=None if task == "demo" else ROOT).returncode)


if __name__ == "__main__":
    main(sys.argv[1:])
