"""p5: a PyBullet rebuild of a 1985 vision-guided GE P-5 robot and its experiments."""

__version__ = "0.1.0"
