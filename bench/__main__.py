"""Run the benchmark suites and write ``bench/results/``: ``python -m bench [pytest args...]``.

Writes ``bench/results/benchmarks.json`` (pytest-benchmark's full record, also autosaved under
``.benchmarks/`` so ``pytest-benchmark compare`` shows regressions across runs) and
``bench/results/README.md``, the tables of the figures with the machine and the command.
"""

import subprocess
import sys
from pathlib import Path

from bench.report import write_report

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"


def main(argv):
    RESULTS.mkdir(exist_ok=True)
    json_path = RESULTS / "benchmarks.json"
    cmd = [sys.executable, "-m", "pytest", str(HERE), "-p", "no:cacheprovider", "--benchmark-only",
           "--benchmark-autosave", f"--benchmark-json={json_path}", "--benchmark-columns=min,mean,stddev,rounds", *argv]
    status = subprocess.run(cmd, cwd=HERE).returncode
    if json_path.exists():
        write_report(json_path, RESULTS / "README.md", "python3 dev.py bench " + " ".join(argv))
    return status


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
