"""The package's layers, bottom first: each module imports only from its own layer or the
layers below (tests/test_layers.py checks it on the import graph; docs/design.md draws it,
from ``scripts/layers.py``).  A module belongs to the most specific entry that is it or a
package above it."""

LAYERS = (
    ("foundation", ("p5cli", "p5cli.config", "p5cli.data", "p5cli.reference", "p5cli.seeding", "p5cli.faults",
                    "p5cli.kinematics", "p5cli.names", "p5cli.layers", "p5cli.lazy")),
    ("science", ("p5cli.plant", "p5cli.vision", "p5cli.estimation", "p5cli.servo")),
    ("infrastructure", ("p5cli.settings", "p5cli.output", "p5cli.provenance", "p5cli.plots", "p5cli.distributed", "p5cli.runner",
                        "p5cli.calibration", "p5cli.experiment")),
    ("experiments", ("p5cli.protocols",)),
    ("studies", ("p5cli.points", "p5cli.sensitivity", "p5cli.identify", "p5cli.speed_curve", "p5cli.sweep")),
    ("presentation", ("p5cli.report", "p5cli.record")),
    ("orchestration", ("p5cli.reproduce",)),
    ("interface", ("p5cli.cli",)),
)


def layer_of(module: str) -> int:
    """The index in LAYERS of the most specific entry that holds ``module`` (ValueError
    for a module in none)."""
    best = None
    for i, (_, names) in enumerate(LAYERS):
        for name in names:
            if (module == name or module.startswith(name + ".")) and (best is None or len(name) > len(best[1])):
                best = (i, name)
    if best is None:
        raise ValueError(f"{module} is in no layer: add it to p5cli.layers.LAYERS")
    return best[0]
