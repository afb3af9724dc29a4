"""The README's example commands, run as written from a scratch folder, in order: each
exits 0 and leaves the files its comment names."""

import re
import shlex
from pathlib import Path

import pytest
from click.testing import CliRunner

from p5cli.cli import cli

ROOT = Path(__file__).resolve().parents[1]


def readme_commands() -> list[tuple[str, str]]:
    """(command, comment) of each ``p5`` line in the README's block of examples."""
    text = (ROOT / "README.md").read_text()
    block = text.split("More, from a scratch folder", 1)[1].split("\n\n`", 1)[0]
    out = []
    for line in block.splitlines():
        if line.startswith("    p5 "):
            command, _, comment = line.strip().partition("#")
            out.append((command.strip(), comment.strip()))
    return out


#: Covered elsewhere: the quick reproduction (tests/test_cli.py runs it once for the suite).
ELSEWHERE = {"p5 reproduce --quick --out r"}


def test_the_examples_are_there():
    commands = [c for c, _ in readme_commands()]
    assert commands[0] == "p5 --help" and len(commands) >= 15
    assert all(c.startswith("p5 ") for c in commands)
    assert set(ELSEWHERE) <= set(commands)


@pytest.mark.slow
def test_every_readme_example_runs_as_written(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    runner = CliRunner()
    for command, comment in readme_commands():
        if command in ELSEWHERE:
            continue
        words = shlex.split(command)
        res = runner.invoke(cli, words[1:])
        assert res.exit_code == 0, f"{command}: {res.output}"
        out = tmp_path / words[words.index("--out") + 1] if "--out" in words else None
        if out is not None:
            assert out.exists(), command
        for made in re.findall(r"-> (results/[\w./-]+)", comment):
            assert (tmp_path / made).exists(), f"{command}: no {made}"
        for name in re.findall(r"\b([\w-]+\.png)\b", comment):
            assert (out / name).exists(), f"{command}: no {name}"
