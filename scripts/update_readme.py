"""Regenerate README.md's parts that come from the committed reference run (results/):
the headline table, the first run and the reproduction's wall time.

    .venv/bin/python scripts/update_readme.py

Each part sits between its markers; tests/test_tables.py fails when one differs from
what this script would write, so the README never shows numbers the run did not make.
"""

from pathlib import Path

from p5cli.report import first_run, headline, run_time

ROOT = Path(__file__).resolve().parents[1]
PARTS = {"headline": headline, "first-run": first_run, "runtime": run_time}


def render(text: str, root: Path) -> str:
    """``text`` with every part between ``<!-- NAME:start ... -->`` and ``<!-- NAME:end -->``
    rewritten from the run in ``root``."""
    for name, make in PARTS.items():
        start, end = f"<!-- {name}:start (scripts/update_readme.py) -->", f"<!-- {name}:end -->"
        a, b = text.index(start) + len(start), text.index(end)
        text = text[:a] + "\n" + make(root) + text[b:]
    return text


def main() -> None:
    path = ROOT / "README.md"
    path.write_text(render(path.read_text(), ROOT / "results"))
    print(f"updated {path}")


if __name__ == "__main__":
    main()
