"""How fast ``p5 ... --help`` answers: every command's help, each a fresh process, the
median and the slowest of several runs, beside the floor of a Python that imports only
NumPy and click (what every command's options need).  Goal: every help under 0.5 s.

    .venv/bin/python benchmarks/bench_cli.py [--runs N]

Run as a user runs it: with compiled bytecode kept (``PYTHONDONTWRITEBYTECODE`` removed
from the children's environment, one warm-up run first), so the figure is the imports'
cost, not the compiler's.  A benchmark prints figures; it asserts nothing.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

from p5cli.cli import cli, run_group

#: The goal for any ``--help``, s.
GOAL_S = 0.5


def _times(argv: list[str], runs: int, env: dict) -> list[float]:
    subprocess.run(argv, env=env, stdout=subprocess.DEVNULL, check=True)  # warm-up: writes the bytecode
    out = []
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run(argv, env=env, stdout=subprocess.DEVNULL, check=True)
        out.append(time.perf_counter() - t0)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description="p5 --help timings")
    ap.add_argument("--runs", type=int, default=7, help="timed runs per command (default 7)")
    args = ap.parse_args()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    script = Path(sys.executable).with_name("p5")  # the console script a user runs
    p5 = [str(script)] if script.exists() else [sys.executable, "-m", "p5cli.cli"]
    floor = _times([sys.executable, "-c", "import numpy, click"], args.runs, env)
    print(f"floor (python importing numpy and click): median {statistics.median(floor):.3f} s")
    helps = [["--help"]] + [[name, "--help"] for name in sorted(cli.commands)] + [["run", "intercept", "--help"]]
    assert "intercept" in run_group.commands
    worst = 0.0
    for h in helps:
        t = _times(p5 + h, args.runs, env)
        med = statistics.median(t)
        worst = max(worst, med)
        print(f"  p5 {' '.join(h):<28} median {med:.3f} s, slowest {max(t):.3f} s")
    print(f"slowest median {worst:.3f} s (goal < {GOAL_S} s: {'met' if worst < GOAL_S else 'not met'})")


if __name__ == "__main__":
    main()
