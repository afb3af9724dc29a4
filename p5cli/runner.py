"""Running an experiment's trials: in this process, in worker processes, or on a Dask
cluster, with a durable journal so an interrupted run resumes.

A trial is a top-level function of one picklable task (a frozen dataclass holding the
plant, the trial's own seed and its settings) that builds its own plant, so results
depend on the task alone, never on which worker ran it or in what order.  Results come
back in task order.  ``run_experiment`` is what every command and ``p5 reproduce`` call:
tasks, trials, summary, plots and the output contract (``p5cli.output``) of one
experiment (``p5cli.experiment``).

The journal (``trials.partial.jsonl``) starts with a header naming the task list's
hash; each finished trial is appended as one JSON line ``{"i": index, "r": result}``,
flushed and fsynced in batches.  A run given the same journal skips the trials it
already holds; a line cut short by a kill is ignored and its trial run again.
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing as mp
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from contextlib import nullcontext
from dataclasses import dataclass
from typing import Any, Callable, ContextManager, Iterator, Sequence

from .experiment import record_rows

#: The trial journal an unfinished run leaves in its folder.
JOURNAL = "trials.partial.jsonl"
#: Journal lines are fsynced at least this often (lines, seconds).
SYNC_EVERY_LINES = 20
SYNC_EVERY_S = 2.0


class JournalError(ValueError):
    """A journal that belongs to another run (other tasks) or is not a p5 journal."""


def tasks_key(tasks: Sequence) -> str:
    """A hash of the task list: a journal resumes only the run it was made by."""
    from .settings import plain

    blob = json.dumps(plain(list(tasks)), sort_keys=True, default=str).encode()
    return hashlib.sha256(blob).hexdigest()[:16]


def _journal_lines(path: Path) -> tuple[dict | None, list[dict]]:
    """The journal at ``path``: its header (None: not a p5 journal) and its whole trial
    lines (a line cut short by a kill is left out)."""
    with open(path) as fh:
        lines = fh.read().split("\n")
    try:
        head = json.loads(lines[0])
    except (json.JSONDecodeError, IndexError):
        head = None
    if not isinstance(head, dict) or head.get("journal") != "p5":
        return None, []
    recs = []
    for line in lines[1:]:
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            continue  # the last line of a killed run may be cut short
        if isinstance(rec, dict) and isinstance(rec.get("i"), int):
            recs.append(rec)
    return head, recs


def read_journal(path: Path, key: str, n: int) -> dict[int, Any]:
    """Results already in the journal at ``path`` (index -> result)."""
    head, recs = _journal_lines(path)
    if head is None:
        raise JournalError(f"{path} is not a p5 trial journal; pass --force to start over")
    if head.get("key") != key or head.get("n") != n:
        raise JournalError(f"{path} was made by a run with other settings or trial counts; "
                           f"use the same options to resume, or --force to start over")
    done: dict[int, Any] = {}
    for rec in recs:
        if 0 <= rec["i"] < n:
            done.setdefault(rec["i"], rec.get("r"))
    return done


def journal_count(path: Path) -> tuple[int, int] | None:
    """(trials held, trials in the run) of the journal at ``path``; None when there is no
    p5 journal there."""
    if not Path(path).exists():
        return None
    head, recs = _journal_lines(path)
    if head is None or not isinstance(head.get("n"), int):
        return None
    return len({r["i"] for r in recs}), head["n"]


class _Journal:
    """The journal at ``path`` (None: none), opened when the first trial's result comes:
    a run that fails before any trial finishes leaves no journal behind."""

    def __init__(self, path: Path | None, key: str, n: int):
        self.path, self.key, self.n = path, key, n
        self.fh = None
        self.pending = 0
        self.last_sync = time.monotonic()

    def _open(self) -> None:
        new = not self.path.exists()
        self.fh = open(self.path, "a")
        if new:
            self.fh.write(json.dumps({"journal": "p5", "key": self.key, "n": self.n}) + "\n")
            self._sync()

    def append(self, i: int, result: Any) -> None:
        if self.path is None:
            return
        if self.fh is None:
            self._open()
        self.fh.write(json.dumps({"i": i, "r": result}) + "\n")
        self.pending += 1
        if self.pending >= SYNC_EVERY_LINES or time.monotonic() - self.last_sync >= SYNC_EVERY_S:
            self._sync()

    def _sync(self) -> None:
        self.fh.flush()
        os.fsync(self.fh.fileno())
        self.pending = 0
        self.last_sync = time.monotonic()

    def close(self) -> None:
        if self.fh is not None:
            self._sync()
            self.fh.close()
            self.fh = None


#: Workers seen dying in this process's runs (a kill fault's proof that the death was real).
DEATHS = {"serial": 0, "pool_breaks": 0}


class _Trial:
    """``fn(task)`` as the runner calls it: the faults injected while it ran mark its
    result (p5cli.faults.mark); with ``die`` (the kill fault's first attempt) the process
    running it exits half-way, as a killed worker would.  Picklable for every runner."""

    def __init__(self, fn: Callable[[dict], Any], die: bool = False):
        self.fn, self.die = fn, die

    def __call__(self, task: dict) -> Any:
        from . import faults

        faults.take_log()
        if self.die and faults.kill_decided(task):
            os._exit(137)  # the worker is killed mid-trial: nothing comes back
        result = record_rows(self.fn(task))
        kinds = faults.take_log()
        if faults.kill_decided(task):
            kinds.append("kill")
        return faults.mark(result, kinds)


def _serial(fn, items) -> Iterator[tuple[int, Any]]:
    from .faults import kill_decided

    trial = _Trial(fn)
    for i, t in items:
        if kill_decided(t):  # a real kill needs a process of its own to die in: the trial's first attempt
            ctx = mp.get_context("spawn")
            proc = ctx.Process(target=_Trial(fn, die=True), args=(t,))
            proc.start()
            proc.join()
            DEATHS["serial"] += int(proc.exitcode != 0)
        yield i, trial(t)


#: The worker pool, kept from one run to the next in this process (``p5 reproduce`` runs
#: every experiment on the same workers; starting a pool of fresh interpreters costs ~1 s).
_POOL: dict = {"pool": None, "workers": 0}


#: How often a worker checks that the process that started it is still alive, s.
PARENT_CHECK_S = 0.5


def _exit_with_parent(parent: int) -> None:
    """A pool worker's initializer: a daemon thread that ends the worker once its parent
    is gone (killed with SIGKILL, nothing tells a pool's workers; they would live on as
    orphans, and with them the resource tracker that waits for them)."""
    import threading

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_CHECK_S)
        os._exit(1)

    threading.Thread(target=watch, name="p5-parent-watch", daemon=True).start()


def _pool(workers: int, fresh: bool = False) -> ProcessPoolExecutor:
    """The kept pool of ``workers`` processes (a new one when ``fresh``, when the count
    differs, or when none is kept)."""
    if fresh or _POOL["pool"] is None or _POOL["workers"] != workers:
        if _POOL["pool"] is not None:
            _POOL["pool"].shutdown(wait=False, cancel_futures=True)
        # spawn: a fresh interpreter per worker, so no PyBullet state or thread is inherited
        _POOL.update(pool=ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"),
                                              initializer=_exit_with_parent, initargs=(os.getpid(),)),
                     workers=workers)
    return _POOL["pool"]


def _processes(fn, items, workers: int) -> Iterator[tuple[int, Any]]:
    # A worker killed mid-trial breaks the pool: every trial it had not returned is run
    # again in a fresh pool.  The kill fault strikes in the first attempt only: a trial it
    # dooms that the break left unstarted runs once, marked fault:kill all the same.
    from concurrent.futures.process import BrokenProcessPool

    pending = list(items)
    first = True
    while pending:
        retry = []
        try:
            pool = _pool(workers, fresh=not first)
            futures = {pool.submit(_Trial(fn, die=first), t): (i, t) for i, t in pending}
        except BrokenProcessPool:  # the kept pool died since the last run
            pool = _pool(workers, fresh=True)
            futures = {pool.submit(_Trial(fn, die=first), t): (i, t) for i, t in pending}
        try:
            for fut in as_completed(futures):
                i, t = futures[fut]
                try:
                    result = fut.result()
                except BrokenProcessPool:
                    if not retry:
                        DEATHS["pool_breaks"] += 1
                    retry.append((i, t))
                    continue
                yield i, result
        finally:  # a run abandoned half-way (an error, an interrupt) leaves nothing queued in the kept pool
            for fut in futures:
                fut.cancel()
        if len(retry) == len(pending) and not first:
            raise RuntimeError("worker processes keep dying on trials the kill fault does not touch")
        pending, first = sorted(retry), False


def _dask(fn, items, scheduler: str) -> Iterator[tuple[int, Any]]:
    from .distributed import client_for

    client = client_for(scheduler)
    futures = {}
    for i, t in items:
        fut = client.submit(fn, t, key=f"p5-trial-{i}-{tasks_key([t])}", pure=False)
        futures[fut] = i
    from distributed import as_completed as dask_completed

    for fut in dask_completed(list(futures)):
        yield futures[fut], fut.result()
    # (on Dask a killed worker's tasks are rescheduled by the scheduler itself; the kill
    # fault's first attempt is left to the process runner, so Dask runs the trial once)


def run_tasks(fn: Callable[[dict], Any], tasks: Sequence[dict], workers: int = 1,
              progress: Callable[[int], None] | None = None, journal: Path | None = None,
              scheduler: str | None = None, resumed: Callable[[int, int], None] | None = None) -> list[Any]:
    """``[fn(t) for t in tasks]``: on ``workers`` processes when > 1, on the Dask cluster at
    ``scheduler`` when given; ``progress(n)`` as trials finish; resumes from ``journal``
    (``resumed(k, n)``, else ``progress(k)``, told how many of the n it held)."""
    n = len(tasks)
    key = tasks_key(tasks)
    done = read_journal(journal, key, n) if journal is not None and journal.exists() else {}
    if done and resumed:
        resumed(len(done), n)
    elif done and progress:
        progress(len(done))
    items = [(i, tasks[i]) for i in range(n) if i not in done]
    from .plant import world

    if world.gui_on():  # p5 --gui: the window is this process's, so every trial runs here
        scheduler, workers = None, 1
    if scheduler:
        stream = _dask(_Trial(fn), items, scheduler)
    elif workers > 1 and len(items) > 1:
        stream = _processes(fn, items, workers)
    else:
        stream = _serial(fn, items)
    jr = _Journal(journal, key, n)
    try:
        for i, result in stream:
            done[i] = result
            jr.append(i, result)
            if progress:
                progress(1)
    finally:
        jr.close()
    return [done[i] for i in range(n)]


# ------------------------------------------------------------ experiments
class UsageError(ValueError):
    """A command's input that is not allowed (exit code 2); ``option`` names the flag."""

    def __init__(self, message: str, option: str | None = None):
        super().__init__(message)
        self.option = option


@dataclass(frozen=True)
class RunOptions:
    """How trials run (the numbers never depend on it): ``workers`` processes or the Dask
    cluster at ``scheduler``; ``resume`` continues from the folder's journal;
    ``progress(total)`` opens a progress display (a context manager whose value has
    ``update(n)``, as click.progressbar), None shows nothing."""

    workers: int = 1
    scheduler: str | None = None
    resume: bool = False
    progress: Callable[[int], ContextManager] | None = None

    def info(self) -> dict:
        """For the manifest."""
        return {"workers": self.workers, "scheduler": self.scheduler}


def output_folder(path: str | Path, force: bool = False, resume: bool = False) -> Path:
    """The output folder, made if missing; UsageError when it is a file, is not writable,
    or already holds results and neither ``force`` (start over) nor ``resume`` is given."""
    if force and resume:
        raise UsageError("--force starts over and --resume continues: pass one of them", "--resume")
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise UsageError(f"{out} exists and is not a folder", "--out")
    if out.exists() and any(out.iterdir()) and not (force or resume):
        held = journal_count(out / JOURNAL)
        if held is not None and not (out / "manifest.json").exists():
            raise UsageError(f"{out} holds an interrupted run ({held[0]} of {held[1]} trials in its journal): pass "
                             f"--resume with the same options to continue it, or --force to start over", "--out")
        raise UsageError(f"{out} already holds results; pass --force to overwrite them", "--out")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"cannot make the folder {out}: {exc.strerror or exc}", "--out") from None
    if not os.access(out, os.W_OK):
        raise UsageError(f"{out} is not writable", "--out")
    return out


def made_by(folder: Path, spec) -> bool:
    """Whether the finished run in ``folder`` ran on plant ``spec`` (its manifest's spec): a
    resumed run keeps only what the same plant made."""
    from .output import read_manifest

    return read_manifest(folder).get("spec") == spec.as_dict()


def is_complete(out: Path) -> bool:
    """A finished experiment folder: its manifest written and no journal left."""
    return (Path(out) / "manifest.json").exists() and not (Path(out) / JOURNAL).exists()


def require_results(path: Path, command: str) -> Path:
    """``path``, or FileNotFoundError naming the command that makes it."""
    if not Path(path).exists():
        raise FileNotFoundError(f"{path} not found; make it with `p5 {command}` (or point to its folder)")
    return Path(path)


def check_inputs(exp, ctx) -> None:
    """FileNotFoundError, naming the command that makes it, unless every folder of another
    experiment's results that ``exp`` reads (``ctx.inputs``) holds the files it needs;
    then the experiment's own check of what they hold (``exp.check``)."""
    for need in exp.inputs:
        for f in need.files:
            require_results(ctx.input(need.experiment) / f, need.experiment)
    exp.check(ctx)


def run_journaled(fn: Callable, tasks: Sequence, out: Path, run: RunOptions) -> list:
    """``run_tasks`` with the journal in ``out``: resumed when ``run.resume``, else afresh."""
    journal = Path(out) / JOURNAL
    if not run.resume:
        journal.unlink(missing_ok=True)
    with run.progress(len(tasks)) if run.progress else nullcontext() as bar:
        return run_tasks(fn, tasks, run.workers, bar.update if bar is not None else None, journal, run.scheduler,
                         getattr(bar, "resumed", None))


def run_experiment(exp, out: Path, ctx, run: RunOptions = RunOptions(), label: str | None = None,
                   plots: bool = True):
    """One experiment into ``out`` (which the caller has checked): its tasks, trials (via
    the journal), summary, further tables, plots (unless not ``plots``: a sensitivity
    point's) and the four files of the output contract.  Nothing is written until every
    trial has finished.  ``label`` replaces the experiment's name in the manifest and
    comparison (a sweep's cells).  Returns the summary and comparison frames."""
    from .output import comparison, manifest, status_counts, write_csv, write_json_atomic
    from .settings import plain

    t_wall = time.perf_counter()
    name = label or exp.name
    check_inputs(exp, ctx)
    records = run_journaled(exp.trial, exp.tasks(ctx), out, run)
    res = exp.summarise(ctx, records)
    for fname, df in res.files.items():
        write_csv(out / fname, df)
    if plots:
        exp.plot(ctx, res, out)
    extra = {"calibration": ctx.calibration.source} if ctx.calibration is not None else {}
    man = manifest(name, ctx.seed, ctx.spec.as_dict(), res.counts or status_counts(res.trials), res.sim_s,
                   time.perf_counter() - t_wall, settings=plain(ctx.settings), **run.info(), **extra,
                   **{f"input_{k}": str(v) for k, v in ctx.inputs.items()}, units=exp.units, **res.manifest)
    write_csv(out / "trials.csv", res.trials)
    write_csv(out / "summary.csv", res.summary)
    comp = comparison(name, exp.table, res.summary)
    write_csv(out / "comparison.csv", comp)
    write_json_atomic(out / "manifest.json", man)
    (out / JOURNAL).unlink(missing_ok=True)  # the run is complete: nothing left to resume
    return res.summary, comp
