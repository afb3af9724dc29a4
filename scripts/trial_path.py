"""The path one Table 4.2 trial takes through the package's files, measured by running it.

    python scripts/trial_path.py [OUT]

runs ``p5 intercept-circular --horizon 5 --trials 1`` in this process (the default plant,
the checkout's results/calibration) under a profiler hook and prints which of the
package's files the calls enter and the calls that cross from one file into another:
each distinct (caller -> callee) edge once, in the order first taken, with how many calls
took it (each a round trip: control goes over and comes back), and the pairs that call
each other both ways (a callback, or a layer that reaches back).  By files, and by
components (a subpackage or a top-level module: protocols/intercept, cli, runner, ...).
Above the science: the edges neither of whose ends is the plant, vision, estimation,
servo or kinematics: the adapter's part of the path.
Nothing is written but OUT (a temporary folder by default).
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "p5cli"
SCIENCE = ("plant/", "vision/", "estimation/", "servo/", "kinematics.py", "_quiet.py")


_FILES: dict[str, str | None] = {}


def _file(code) -> str | None:
    """The package file (relative to p5cli/) of a code object, None outside the package."""
    name = code.co_filename
    if name not in _FILES:
        try:
            _FILES[name] = str(Path(name).resolve().relative_to(PACKAGE))
        except ValueError:
            _FILES[name] = None
    return _FILES[name]


def main() -> None:
    from click.testing import CliRunner

    sys.path.insert(0, str(ROOT))
    from p5cli.cli import cli

    edges: dict[tuple[str, str], int] = {}

    def hook(frame, event, arg):
        if event != "call":
            return
        callee = _file(frame.f_code)
        caller_frame = frame.f_back
        while caller_frame is not None and _file(caller_frame.f_code) is None:
            caller_frame = caller_frame.f_back  # through the library frames (click, pandas) to our caller
        caller = _file(caller_frame.f_code) if caller_frame is not None else None
        if callee and caller and callee != caller:
            edges[(caller, callee)] = edges.get((caller, callee), 0) + 1

    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp()) / "trial"
    args = ["intercept-circular", "--horizon", "5", "--trials", "1", "--out", str(out),
            "--calibration", str(ROOT / "results" / "calibration" / "calibration.json")]
    sys.setprofile(hook)
    try:
        res = CliRunner().invoke(cli, args, catch_exceptions=False)
    finally:
        sys.setprofile(None)
    if res.exit_code != 0:
        raise SystemExit(res.output)
    for view, key in (("files", lambda f: f), ("components", component)):
        e2: dict[tuple[str, str], int] = {}
        for (a, b), n in edges.items():
            if key(a) != key(b):
                e2[(key(a), key(b))] = e2.get((key(a), key(b)), 0) + n
        report(view, e2)


def component(path: str) -> str:
    """A file's component: its subpackage (protocols/intercept, cli, plant, ...) or, for a
    top-level module, the module (a module that became a package stays one component)."""
    parts = path.removesuffix(".py").split("/")
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return "/".join(parts[:2]) if parts[0] == "protocols" else parts[0]


def report(view: str, edges: dict) -> None:
    nodes = sorted({f for e in edges for f in e})
    def science(node: str) -> bool:
        return any(node == s.strip("/").removesuffix(".py") or node.startswith(s) for s in SCIENCE)

    above = [e for e in edges if not (science(e[0]) or science(e[1]))]
    both_ways = sorted({tuple(sorted(e)) for e in above if (e[1], e[0]) in edges})
    print(f"by {view}: {len(nodes)} entered; {len(edges)} distinct caller -> callee edges, {len(above)} above the "
          f"science; pairs calling each other both ways above it: {len(both_ways)}")
    for a, b in above:
        print(f"  {a} -> {b}  ({edges[(a, b)]})")
    print("  both ways:", ", ".join(f"{a} <-> {b}" for a, b in both_ways) or "none")


if __name__ == "__main__":
    main()
