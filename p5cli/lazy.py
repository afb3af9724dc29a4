"""Modules imported when first used, so that ``p5 --help`` answers without loading pandas,
SciPy, PyBullet or matplotlib (together ~0.8 s of a 1.0 s start).

``pd = lazy_module("pandas", __name__, "pd")`` stands for ``import pandas as pd``: the first
attribute read imports the module and puts it in the owner module's globals under its alias,
so every later read in that module is the plain module (no proxy on a hot path such as the
physics step).  Annotations stay strings (``from __future__ import annotations``), so a
signature's ``pd.DataFrame`` loads nothing.
"""

from __future__ import annotations

import importlib
import sys
from typing import Callable


class LazyModule:
    """Stands in for module ``name`` in module ``owner``'s globals under ``alias`` until the
    first attribute read; ``before`` (a context manager factory) wraps the import itself."""

    def __init__(self, name: str, owner: str, alias: str, before: Callable | None = None):
        self._lazy = (name, owner, alias, before)

    def _load(self):
        name, owner, alias, before = self._lazy
        if before is None:
            mod = importlib.import_module(name)
        else:
            with before():
                mod = importlib.import_module(name)
        home = sys.modules.get(owner)
        if home is not None and vars(home).get(alias) is self:
            setattr(home, alias, mod)
        return mod

    def __getattr__(self, attr: str):
        if attr == "_lazy":  # not yet set (copy, pickle): no recursion
            raise AttributeError(attr)
        return getattr(self._load(), attr)

    def __repr__(self) -> str:
        return f"<lazy module {self._lazy[0]!r} of {self._lazy[1]}>"


def lazy_module(name: str, owner: str, alias: str, before: Callable | None = None) -> LazyModule:
    """``import name as alias`` in module ``owner``, deferred to the first use."""
    return LazyModule(name, owner, alias, before)
