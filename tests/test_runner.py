"""Runs that scale and survive: the journal, resume after SIGKILL, processes and Dask
giving the same trials as one worker."""

import json
import signal
import subprocess
import sys

import pandas as pd
import pytest
from click.testing import CliRunner

from p5cli.cli import cli
from p5cli.runner import JournalError, read_journal, run_tasks, tasks_key


def square(task):
    return {"i": task["i"], "sq": task["i"] ** 2}


TASKS = [{"i": i} for i in range(12)]


def test_journal_resumes_without_losing_or_repeating(tmp_path):
    journal = tmp_path / "j.jsonl"
    calls = []

    def counted(t):
        calls.append(t["i"])
        if len(calls) == 5:
            raise KeyboardInterrupt  # the run dies after four trials
        return square(t)

    with pytest.raises(KeyboardInterrupt):
        run_tasks(counted, TASKS, journal=journal)
    assert len(read_journal(journal, tasks_key(TASKS), len(TASKS))) == 4
    # a kill can cut the last line short: it is ignored and its trial runs again
    with open(journal, "a") as fh:
        fh.write('{"i": 4, "r": {"i": 4, "s')
    calls.clear()
    out = run_tasks(lambda t: (calls.append(t["i"]), square(t))[1], TASKS, journal=journal)
    assert out == [square(t) for t in TASKS]
    assert sorted(calls) == list(range(4, 12))


def test_journal_of_another_run_is_refused(tmp_path):
    journal = tmp_path / "j.jsonl"
    run_tasks(square, TASKS[:3], journal=journal)
    with pytest.raises(JournalError, match="other settings"):
        run_tasks(square, TASKS, journal=journal)
    (tmp_path / "junk.jsonl").write_text("hello\n")
    with pytest.raises(JournalError, match="not a p5"):
        run_tasks(square, TASKS, journal=tmp_path / "junk.jsonl")


def test_a_run_that_fails_before_any_trial_finishes_leaves_no_journal(tmp_path):
    journal = tmp_path / "j.jsonl"

    def broken(t):
        raise RuntimeError("the plant would not build")

    with pytest.raises(RuntimeError):
        run_tasks(broken, TASKS, journal=journal)
    assert not journal.exists()  # so the next plain run is not refused, nor a --resume of "other settings"
    assert run_tasks(square, TASKS, journal=journal) == [square(t) for t in TASKS]


def test_a_resumed_run_says_how_many_trials_it_found():
    from p5cli.cli.progress import LineProgress
    import io

    out, clock = io.StringIO(), iter([0.0, 0.0, 10.0])  # made, opened, after the 2 new trials
    with LineProgress(10, "demo", file=out, clock=lambda: next(clock)) as bar:
        bar.resumed(4, 10)
        bar.update(2)  # 2 trials in 10 s: 4 left, ETA 20 s (the journal's 4 are not counted in the rate)
    text = out.getvalue()
    assert "demo: resumed 4 of 10 trials from the journal" in text
    assert "demo: 6/10 done (60%), 10 s, ETA 20 s" in text, text


@pytest.mark.slow
def test_processes_and_dask_give_the_serial_results(tmp_path, calibration_file):
    pytest.importorskip("distributed")
    from distributed import LocalCluster

    args = ["repeatability", "--trials", 6, "--calibration", calibration_file, "--plant", "documented", "--seed", 5]
    outs = {}
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        for name, extra in (("serial", []), ("pool", ["--workers", 2]), ("dask", ["--scheduler", cluster.scheduler_address])):
            out = tmp_path / name
            res = CliRunner().invoke(cli, [str(a) for a in [*args, "--out", out, *extra]])
            assert res.exit_code == 0, res.output
            outs[name] = (out / "trials.csv").read_text()
    assert outs["serial"] == outs["pool"] == outs["dask"]
    assert len(pd.read_csv(tmp_path / "dask" / "trials.csv")) == 6


def test_unanswered_scheduler_is_a_one_line_error(tmp_path, calibration_file, dead_scheduler):
    res = CliRunner().invoke(cli, ["repeatability", "--trials", "1", "--out", str(tmp_path / "o"), "--calibration",
                                   str(calibration_file), "--plant", "documented", "--scheduler", dead_scheduler])
    assert res.exit_code == 1 and "no Dask scheduler answers" in res.output and "Traceback" not in res.output
    assert not (tmp_path / "o" / "trials.csv").exists()


def test_bad_scheduler_address_is_a_usage_error(tmp_path):
    res = CliRunner().invoke(cli, ["repeatability", "--out", str(tmp_path / "o"), "--scheduler", "localhost"])
    assert res.exit_code == 2 and "tcp://HOST:PORT" in res.output


#: The CLI in a process that SIGKILLs itself right after the first journal sync holding
#: more than 12 trials: a kill mid-run at a point the test chooses, not a race between a
#: polling loop and the run (which a loaded machine could lose either way).
_DIE_AFTER_SYNC = """
import os, signal, sys
from p5cli import runner
real = runner._Journal._sync
def sync(self):
    real(self)
    if self.path is not None and self.path.read_text().count(chr(10)) > 13:
        os.kill(os.getpid(), signal.SIGKILL)
runner._Journal._sync = sync
from p5cli.cli import main
sys.argv[0] = "p5"
main()
"""


@pytest.mark.slow
def test_sigkill_mid_run_then_resume_equals_an_uninterrupted_run(tmp_path, calibration_file):
    n = 30
    from p5cli.settings import settings_path

    one = tmp_path / "repeatability.toml"  # a chain per loop: 30 tasks, so the kill lands mid-run
    one.write_text(settings_path("repeatability").read_text().replace("chain_loops = 10 ", "chain_loops = 1 ", 1))
    args = ["repeatability", "--trials", str(n), "--seed", "3", "--calibration", str(calibration_file), "--plant", "documented",
            "--settings", str(one)]
    base = [sys.executable, "-m", "p5cli.cli", *args]
    whole = tmp_path / "whole"
    subprocess.run([*base, "--out", str(whole)], check=True, capture_output=True)
    cut = tmp_path / "cut"
    proc = subprocess.run([sys.executable, "-c", _DIE_AFTER_SYNC, *args, "--out", str(cut)], capture_output=True)
    assert proc.returncode == -signal.SIGKILL, proc.stderr[-2000:]
    journal = cut / "trials.partial.jsonl"
    kept = journal.read_text().count("\n") - 1
    assert 0 < kept < n and not (cut / "trials.csv").exists()
    # without --resume the folder is refused, nothing is lost
    res = CliRunner().invoke(cli, [*map(str, base[3:]), "--out", str(cut)])
    assert res.exit_code == 2 and journal.exists()
    assert f"holds an interrupted run ({kept} of {n} trials in its journal): pass --resume" in res.output
    res = CliRunner().invoke(cli, [*map(str, base[3:]), "--out", str(cut), "--resume"])
    assert res.exit_code == 0, res.output
    assert f"resumed {kept} of {n} trials from the journal" in res.output
    assert (cut / "trials.csv").read_text() == (whole / "trials.csv").read_text()
    assert (cut / "summary.csv").read_text() == (whole / "summary.csv").read_text()
    assert not journal.exists()
    trials = pd.read_csv(cut / "trials.csv")
    assert sorted(trials.trial) == list(range(n))
    man = json.loads((cut / "manifest.json").read_text())
    assert man["counts_by_status"] == {"ok": n}
    # resuming a complete run changes nothing
    res = CliRunner().invoke(cli, [*map(str, base[3:]), "--out", str(cut), "--resume"])
    assert res.exit_code == 0 and "nothing to resume" in res.output


@pytest.mark.slow
def test_workers_exit_when_their_parent_is_killed(tmp_path, calibration_file):
    import os
    import time

    proc = subprocess.Popen([sys.executable, "-m", "p5cli.cli", "repeatability", "--trials", "400", "--workers", "2",
                             "--calibration", str(calibration_file), "--plant", "documented", "--out",
                             str(tmp_path / "o")], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

    def children():
        out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(proc.pid)], capture_output=True, text=True).stdout
        return [int(p) for p in out.split()]

    deadline = time.monotonic() + 60
    while len(children()) < 3 and time.monotonic() < deadline:  # two workers and the resource tracker
        time.sleep(0.2)
    kids = children()
    assert len(kids) >= 2, kids
    proc.kill()
    proc.wait()
    deadline = time.monotonic() + 10
    alive = kids
    while alive and time.monotonic() < deadline:
        time.sleep(0.2)
        alive = [k for k in kids if os.path.exists(f"/proc/{k}") and
                 "zombie" not in open(f"/proc/{k}/status").read().lower()]
    assert not alive, f"orphans left alive: {alive}"


def test_a_refused_scheduler_port_is_told_from_one_that_listens(dead_scheduler):
    """A port nothing listens on is refused at once (no 10 s of Client retries); a
    listening one, or an address the probe cannot judge, is left to the Client."""
    import socket

    from p5cli.distributed import _refused

    assert _refused(dead_scheduler, 1.0)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        assert not _refused(f"tcp://127.0.0.1:{s.getsockname()[1]}", 1.0)
    assert not _refused("tcp://127.0.0.1:notaport", 1.0)
