"""Plant benchmark: physics steps per second and milliseconds per rendered frame.

Run with `make bench`.  A benchmark prints figures; it asserts nothing.
"""

import time

from p5cli.kinematics import working_joints
from p5cli.plant import Plant, Static


def main() -> None:
    with Plant(seed=0) as plant:
        plant.place_object(Static(92.0, 3.0))
        n = 4800
        t = time.perf_counter()
        plant.step(n * plant.dt)
        held = n / (time.perf_counter() - t)
        t = time.perf_counter()
        steps0 = plant._steps
        for xy in [(110.0, -20.0), (70.0, 25.0), (90.0, 0.0)]:
            plant.move_to(working_joints(*xy))
        moving = (plant._steps - steps0) / (time.perf_counter() - t)
        frames = 60
        t = time.perf_counter()
        for _ in range(frames):
            plant.render_clean()
        render_ms = 1e3 * (time.perf_counter() - t) / frames
        t = time.perf_counter()
        for _ in range(frames):
            plant.snap()
        snap_ms = 1e3 * (time.perf_counter() - t) / frames
        realtime = held * plant.dt
    print(f"physics steps per second (holding a pose, dt = {plant.dt * 1e3:.3f} ms): {held:,.0f}")
    print(f"physics steps per second (during moves):                  {moving:,.0f}")
    print(f"sim seconds per wall second (holding):                    {realtime:.1f}")
    print(f"ms per rendered 256 x 240 frame (TinyRenderer):           {render_ms:.1f}")
    print(f"ms per snap (render + noise + threshold + frame wait):    {snap_ms:.1f}")


if __name__ == "__main__":
    main()
