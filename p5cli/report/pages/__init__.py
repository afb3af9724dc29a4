"""Each experiment's part of REPORT.md: its table and its explanation in words, computed
from the run's files.

A page is registered for an experiment's class (``@page(Intercept)``); the report asks
``page_for(exp)``: the page of the experiment's class or of its nearest base that has one,
else the default page (simulated / thesis (ratio) per row and quantity, the counts, no
explanation).  The experiments never import their pages: the science and its adapter sit
below, the words about a run above.
"""

from .base import PAGES, Page, page, page_for
from . import (compare_estimators, grasp, intercept, kalman, laser_depth,  # each registers its page
               look_noise, repeatability, servo, shape_bias, static_imaging, timing)

__all__ = ["PAGES", "Page", "page", "page_for"]
