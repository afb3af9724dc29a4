"""Seeds that depend only on (experiment seed, keys), never on execution order."""

from __future__ import annotations

import zlib

import numpy as np


def derive_seed(seed: int, *keys) -> int:
    """A 32-bit seed from ``seed`` and any ints or strings (e.g. a stream name and a trial
    index): the same inputs give the same seed in any process, on any worker."""
    words = [int(seed)]
    for k in keys:
        words.append(zlib.crc32(k.encode()) if isinstance(k, str) else int(k))
    return int(np.random.SeedSequence(words).generate_state(1)[0])
