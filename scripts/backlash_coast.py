"""Diagnostic: how far a still disk's image moves during a Table 4.2 look that follows a
move home, against the same look after a long rest, on a plant with its held-pose
disturbances and impulse noise off (so what is left is the arm itself).

A Table 4.2 row's loops run one after another (ch. IV): the arm is sent home, the setup
waits ``settle_s`` (1 s) and the three images follow 0.25 s apart.  The encoders sit on the
motors (p. 59), so a move ends where the motors are; a link inside its gear's backlash has
nothing but the meshed teeth's damping to stop it, and an unloaded link (the base's
vertical axis) coasts through its dead band for seconds.  This prints, over random moves
(targets uniform over the start box, each move with its own seed), the RMS of each joint's
change over the look (mrad), the disk's fractional cross-hairs centre's change from image
1 to 3 (zoomed px), and the share of looks whose INTEGER centre changes on each axis,
after a move home and after a 2 s rest at home instead of the moves.

    .venv/bin/python scripts/backlash_coast.py [--moves 40] [--plant NAME|FILE]
"""

from __future__ import annotations

import argparse

import numpy as np

from p5cli.kinematics import home_joints, working_joints
from p5cli.plant import Plant, load_spec
from p5cli.plant.targets import Static
from p5cli.vision import crosshairs_centre
from second_difference import DISTURBANCES  # the held-pose disturbances (scripts/ is on the path)


def look(plant: Plant, settle_s: float, interval_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Joint change (rad), fractional and INTEGER centre change (zoomed px) over a look."""
    plant.step(settle_s)
    q0 = plant.joints().copy()
    frac, whole = [], []
    for k in range(3):
        if k:
            plant.step(interval_s)
        b = plant.snap().binary
        frac.append(crosshairs_centre(b))
        whole.append(crosshairs_centre(b, integer=True))
    return plant.joints() - q0, np.subtract(frac[2], frac[0]), np.subtract(whole[2], whole[0])


def measure(spec, moves: int, seed: int, after_move: bool, settle_s=1.0, interval_s=0.25, box_cm=8.0):
    rng = np.random.default_rng([seed, int(after_move)])
    dq, df, dw = [], [], []
    q_home = home_joints(spec.geometry.home_xyz_cm)
    for _ in range(moves):
        with Plant(seed=int(rng.integers(2 ** 31)), spec=spec) as p:
            p.laser_on = False
            x, y = 80.0 + rng.uniform(-box_cm, box_cm), rng.uniform(-box_cm, box_cm)
            p.place_object(Static(80.0 + rng.uniform(-2, 2), rng.uniform(-2, 2)))
            p.step(1.0)
            if after_move:
                p.move_to(working_joints(x, y))
                p.step(0.5)
                p.move_to(q_home)
            else:
                p.step(2.0)
            a, b, c = look(p, settle_s, interval_s)
        dq.append(a)
        df.append(b)
        dw.append(c)
    return np.array(dq), np.array(df), np.array(dw)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--moves", type=int, default=40, help="random moves per case")
    ap.add_argument("--plant", default=None,
                    help="a plant NAME (identified, documented) or FILE (default: the identified plant, as every command)")
    args = ap.parse_args()
    spec = load_spec(args.plant).with_overrides({"disturbance": {k: 0.0 for k in DISTURBANCES},
                                                 "camera": {"impulse_prob": 0.0}})
    print(f"{'case':<22} {'joint change RMS over the look (mrad)':<40} {'centre 1->3 RMS x, y':<22} "
          f"{'INTEGER changes x, y'}")
    for name, after in (("after a move home", True), ("after a rest", False)):
        dq, df, dw = measure(spec, args.moves, 0, after)
        rq = " ".join(f"{v:.3f}" for v in np.sqrt((dq ** 2).mean(axis=0)) * 1e3)
        rf = np.sqrt((df ** 2).mean(axis=0))
        fw = (dw != 0).mean(axis=0)
        print(f"{name:<22} {rq:<40} {rf[0]:.3f}, {rf[1]:.3f}{'':<10} {fw[0]:.2f}, {fw[1]:.2f}", flush=True)


if __name__ == "__main__":
    main()
