"""Regenerate README.md's headline table from the committed reference run (results/).

    .venv/bin/python scripts/update_readme.py

The table sits between the markers below; tests/test_tables.py fails when it differs from
what this script would write, so the README never shows numbers the run did not make.
"""

from pathlib import Path

from p5cli.report import headline

ROOT = Path(__file__).resolve().parents[1]
START, END = "<!-- headline:start (scripts/update_readme.py) -->", "<!-- headline:end -->"


def render(text: str, table: str) -> str:
    a, b = text.index(START) + len(START), text.index(END)
    return text[:a] + "\n" + table + text[b:]


def main() -> None:
    path = ROOT / "README.md"
    path.write_text(render(path.read_text(), headline(ROOT / "results")))
    print(f"updated {path}")


if __name__ == "__main__":
    main()
