"""Predictors of where the object will be (thesis pp. 62-66 and beyond)."""

from .thesis import CATCH_UP_CM, VARIANTS, catch_up_hold, thesis_predict

__all__ = ["CATCH_UP_CM", "VARIANTS", "catch_up_hold", "thesis_predict"]
