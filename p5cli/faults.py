"""Injected faults: ``--faults drop=0.05,burst=0.01,stall=0.002,hide=0.01,kill=0.01``.

Each kind is a probability per event:

- ``drop``: per frame, the digitiser misses it: the frame comes back black (no object).
- ``burst``: per frame, a burst of impulse noise: ``BURST_FRACTION`` of its pixels flip to
  black or white before the input LUT.
- ``hide``: per frame, the target is lost from view: something passes over it (the
  object is not in the rendered image).
- ``stall``: per CAMAC tick, one joint (chosen at random) stalls: its drive is commanded
  zero velocity for ``STALL_S`` whatever the CAMAC asks.
- ``kill``: per trial, the worker process running it dies mid-trial (``os._exit``); the
  runner starts a fresh worker and runs the trial again from its task.

The faults draw from their own random stream (the trial's seed and ``FAULT_STREAM``), so
a run with faults off gives exactly the numbers of a run without the option, and the same
seed gives the same faults on one worker, many, or Dask.  A trial a fault touched carries
the status ``fault:KIND`` (the first kind that touched it), whatever its outcome, and is
left out of every statistic (they use ``ok`` trials only); the counts by status are in
every manifest and in REPORT.md.
"""

from __future__ import annotations

import math

import numpy as np

#: The fault kinds, in the order they are reported.
FAULT_KINDS = ("drop", "burst", "hide", "stall", "kill")
#: The kinds that touch one frame (a protocol with one row per frame marks those rows itself).
FRAME_KINDS = ("drop", "burst", "hide")
#: A burst flips this fraction of a frame's pixels.
BURST_FRACTION = 0.05
#: A stalled joint stays stalled this long (sim s).
STALL_S = 0.5
#: The faults' own stream, mixed with a trial's seed.
FAULT_STREAM = 0xFA17
#: Kinds injected in this process since the last ``take_log()`` (the runner reads it per trial).
_LOG: list[str] = []


class FaultSpecError(ValueError):
    """A ``--faults`` value that is not KIND=PROBABILITY pairs of the known kinds."""


def parse_faults(text: str | None) -> dict[str, float]:
    """``"drop=0.05,stall=0.002"`` -> ``{"drop": 0.05, "stall": 0.002}``; ``""``/None -> {}."""
    if text is None or not text.strip():
        return {}
    out: dict[str, float] = {}
    for part in text.split(","):
        if "=" not in part:
            raise FaultSpecError(f"{part.strip()!r} is not KIND=PROBABILITY; kinds: {', '.join(FAULT_KINDS)}")
        kind, value = (s.strip() for s in part.split("=", 1))
        if kind not in FAULT_KINDS:
            raise FaultSpecError(f"unknown fault kind {kind!r}; kinds: {', '.join(FAULT_KINDS)}")
        try:
            p = float(value)
        except ValueError:
            raise FaultSpecError(f"{kind}={value!r}: the probability must be a number in [0, 1]") from None
        if not (math.isfinite(p) and 0.0 <= p <= 1.0):
            raise FaultSpecError(f"{kind}={value}: the probability must be a number in [0, 1]")
        if kind in out:
            raise FaultSpecError(f"fault kind {kind!r} given twice")
        out[kind] = p
    return out


def record(kind: str) -> None:
    _LOG.append(kind)


def take_log() -> list[str]:
    """The kinds injected since the last call (in order), and start afresh."""
    out = list(_LOG)
    _LOG.clear()
    return out


def kill_decided(task) -> bool:
    """Whether the ``kill`` fault takes this trial's worker down (a pure function of the
    task: its plant's fault rates and its seed, so every runner decides the same)."""
    spec = getattr(task, "spec", None)
    seed = getattr(task, "seed", None)
    p = float(spec.fault_rates().get("kill", 0.0)) if spec is not None else 0.0
    if p <= 0.0 or seed is None:
        return False
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), FAULT_STREAM, 1]))
    return bool(rng.random() < p)


def mark(result, kinds: list[str]):
    """Give every status in ``result`` (a trial's dict, its rows, lists of them) the
    status ``fault:KIND`` of the first kind in ``kinds``; rows that carry their own
    ``fault`` field (marked frame by frame by their protocol) are left as they are."""
    if not kinds:
        return result
    status = f"fault:{kinds[0]}"
    if isinstance(result, list):
        return [mark(r, kinds) for r in result]
    if isinstance(result, dict):
        out = dict(result)
        if "status" in out:
            if "fault" not in out:
                out["status"] = status
            elif out["fault"]:
                out["status"] = f"fault:{out['fault']}"
            else:  # a row its protocol found clean of frame faults: only the trial-wide kinds apply
                wide = [k for k in kinds if k not in FRAME_KINDS]
                if wide:
                    out["status"] = f"fault:{wide[0]}"
        if isinstance(out.get("rows"), list):
            out["rows"] = [mark(r, kinds) for r in out["rows"]]
        return out
    return result


class FaultInjector:
    """The plant's fault source: ``spec_faults`` from the spec's ``faults`` entry."""

    def __init__(self, spec_faults: dict | None, seed: int):
        self.p = {k: float(v) for k, v in (spec_faults or {}).items() if k in FAULT_KINDS}
        self.rng = np.random.default_rng(np.random.SeedSequence([int(seed), FAULT_STREAM, 0]))
        self.stall_until = None  # (joint, end step) of a stall in progress

    @property
    def active(self) -> bool:
        return any(v > 0 for k, v in self.p.items() if k != "kill")

    def _hit(self, kind: str) -> bool:
        p = self.p.get(kind, 0.0)
        if p <= 0.0:
            return False
        hit = bool(self.rng.random() < p)
        if hit:
            record(kind)
        return hit

    def frame_faults(self) -> tuple[bool, bool, bool]:
        """(drop, burst, hide) for the next frame."""
        return self._hit("drop"), self._hit("burst"), self._hit("hide")

    def burst(self, grey: np.ndarray) -> np.ndarray:
        """``grey`` with ``BURST_FRACTION`` of its pixels flipped to 0 or 255."""
        out = grey.copy()
        flip = self.rng.random(grey.shape) < BURST_FRACTION
        out[flip] = np.where(self.rng.random(int(flip.sum())) < 0.5, 0, 255).astype(grey.dtype)
        return out

    def stalled_joint(self, step: int, dt_s: float) -> int | None:
        """The joint stalled at this CAMAC tick (or None); a new stall may start here."""
        if self.stall_until is not None and step < self.stall_until[1]:
            return self.stall_until[0]
        self.stall_until = None
        if self._hit("stall"):
            joint = int(self.rng.integers(5))
            self.stall_until = (joint, step + int(round(STALL_S / dt_s)))
            return joint
        return None
