"""RotorPy flying its default quadrotor on a circle at 1 kHz for 10 s, timed beside rotorsmc.

Usage::

    pip install "rotorsmc[bench]"      # or: pip install rotorpy
    python benchmarks/bench_rotorpy.py [--duration 10] [--repeats 5] [--rotorpy-repeats 1]
                                       [--json rotorpy.json]

RotorPy (https://github.com/spencerfolk/rotorpy) is an optional dependency (the ``bench``
extra). Without it this script says so and exits 0 without measuring anything.

**The vehicles differ, so this is not a like-for-like comparison.** RotorPy flies its default
vehicle, the Crazyflie quadrotor (``rotorpy.vehicles.crazyflie_params``, 30 g), with its own
SE(3) geometric controller (``SE3Control``) on its ``ThreeDCircularTraj`` (radius 1 m at
0.2 Hz, no wind), through its own ``simulate`` loop (``Environment.run``: motor dynamics,
rotor and frame drag, an IMU and a motion-capture model, each step integrated by scipy's
adaptive ``solve_ivp(RK45)``). rotorsmc flies the paper's hexarotor (Table 1) under PD, with
fixed-step Bogacki-Shampine, without sensor models. RotorPy cannot fly the hexarotor at all:
its control allocation inverts the square 4 x n matrix ``f_to_TM`` with ``numpy.linalg.inv``,
which exists only for n = 4 rotors (the hexarotor's is 4 x 6). So the figure is the ratio of
steps per second of two simulators each flying what it can, at the same 1 kHz step, measured
in the same process:

* RotorPy's ``Environment.run`` (its own loop) over ``--duration`` s, and a minimal loop of
  the same vehicle, controller and trajectory without the sensor models (the loop RotorPy's
  examples write by hand), to show how much of its time the sensors take;
* rotorsmc's single-run steps per second on the 100 s paper scenario (the figure of
  ``bench_single.py``), and on a circle of the same size and rate for ``--duration`` s.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.metadata
import math
import time

import numpy as np
from _machine import best_of, common_arguments, start

from rotorsmc import Scenario, paper_scenario, simulate
from rotorsmc.controllers import PD
from rotorsmc.reference import Circle

RATE_HZ = 1000.0  # simulation rate of both simulators, Hz (h = 1 ms)
RADIUS = 1.0  # m
FREQUENCY = 0.2  # Hz: one lap every 5 s


def missing_rotorpy() -> str | None:
    """Why RotorPy cannot be used here, or None when it can."""
    try:
        for mod in (
            "rotorpy.environments",
            "rotorpy.vehicles.multirotor",
            "rotorpy.vehicles.crazyflie_params",
            "rotorpy.controllers.quadrotor_control",
            "rotorpy.trajectories.circular_traj",
        ):
            importlib.import_module(mod)
    except Exception as exc:  # any import failure means: not usable, say why
        return f"{type(exc).__name__}: {exc}"
    return None


def rotorpy_parts():
    """RotorPy's default quadrotor, its SE(3) controller and a circle; the initial state."""
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.trajectories.circular_traj import ThreeDCircularTraj
    from rotorpy.vehicles.crazyflie_params import quad_params
    from rotorpy.vehicles.multirotor import Multirotor

    trajectory = ThreeDCircularTraj(
        center=np.zeros(3),
        radius=np.array([RADIUS, RADIUS, 0.0]),
        freq=np.array([FREQUENCY, FREQUENCY, 0.0]),
    )
    hover = math.sqrt(
        quad_params["mass"] * 9.81 / (quad_params["num_rotors"] * quad_params["k_eta"])
    )
    start = trajectory.update(0.0)
    x0 = {
        "x": start["x"],
        "v": start["x_dot"],
        "q": np.array([0.0, 0.0, 0.0, 1.0]),
        "w": np.zeros(3),
        "wind": np.zeros(3),
        "rotor_speeds": np.full(quad_params["num_rotors"], hover),
    }
    vehicle = Multirotor(quad_params, initial_state=x0)
    return vehicle, SE3Control(quad_params), trajectory, x0


def fly_environment(duration: float) -> dict:
    """RotorPy's own loop, ``Environment.run``, for ``duration`` s at 1 kHz."""
    from rotorpy.environments import Environment

    np.random.seed(0)  # noqa: NPY002 (RotorPy draws its sensor noise from the global generator)
    vehicle, controller, trajectory, _ = rotorpy_parts()
    env = Environment(
        vehicle=vehicle, controller=controller, trajectory=trajectory, sim_rate=RATE_HZ
    )
    t0 = time.perf_counter()
    out = env.run(t_final=duration, terminate=False, plot=False, animate_bool=False)
    wall = time.perf_counter() - t0
    steps = out["time"].size - 1
    err = np.linalg.norm(out["state"]["x"] - out["flat"]["x"], axis=1)
    return {"wall": wall, "steps": steps, "exit": str(out["exit"]), "max_error": float(err.max())}


def fly_minimal(duration: float, count_rhs: bool = False) -> dict:
    """Vehicle, controller and trajectory stepped by hand, without the sensor models."""
    vehicle, controller, trajectory, state = rotorpy_parts()
    calls = [0]
    if count_rhs:
        rhs = vehicle._s_dot_fn

        def counted(t, s, cmd):
            calls[0] += 1
            return rhs(t, s, cmd)

        vehicle._s_dot_fn = counted
    h = 1.0 / RATE_HZ
    n = round(duration * RATE_HZ)
    t0 = time.perf_counter()
    flat = trajectory.update(0.0)
    control = controller.update(0.0, state, flat)
    for k in range(1, n + 1):
        state = vehicle.step(state, control, h)
        flat = trajectory.update(k * h)
        control = controller.update(k * h, state, flat)
    wall = time.perf_counter() - t0
    return {
        "wall": wall,
        "steps": n,
        "rhs_per_step": calls[0] / n,
        "error": float(np.linalg.norm(state["x"] - flat["x"])),
    }


def rotorsmc_circle(duration: float) -> Scenario:
    """The paper's hexarotor under PD on a circle like RotorPy's, no disturbances."""
    omega = 2.0 * math.pi * FREQUENCY
    ref = Circle(center=(0.0, 0.0, 1.0), radius=RADIUS, angular_rate=omega)
    x0 = (RADIUS, 0.0, 0.0, RADIUS * omega, 1.0) + (0.0,) * 7
    return Scenario(
        name="circle",
        duration=duration,
        log_every=0,
        reference=ref,
        initial_state=x0,
        controller=PD(),
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    common_arguments(parser, repeats=5)
    parser.add_argument("--duration", type=float, default=10.0, help="simulated s (RotorPy)")
    parser.add_argument(
        "--rotorpy-repeats",
        type=int,
        default=1,
        help="timed repeats of each RotorPy loop (each takes ~10-20 s)",
    )
    args = parser.parse_args(argv)
    report = start("bench_rotorpy", "RotorPy's default quadrotor vs rotorsmc, steps per second")
    why = missing_rotorpy()
    if why is not None:
        report.note(
            f"RotorPy is not available ({why}); nothing measured. Install it with "
            "`pip install 'rotorsmc[bench]'` (or `pip install rotorpy`)."
        )
        report.write(args.json)
        return 0
    import rotorpy

    report.note(f"RotorPy {importlib.metadata.version('rotorpy')} at {rotorpy.__file__}")
    report.note(
        "the vehicles differ: RotorPy flies its Crazyflie quadrotor (SE3Control, "
        "solve_ivp RK45 per step, motor and drag models); rotorsmc the paper's "
        "hexarotor (PD, fixed-step BS3). RotorPy cannot fly the hexarotor: its "
        "allocation inverts the 4 x n matrix f_to_TM, square only for 4 rotors."
    )

    # rotorsmc first (it is quick), then RotorPy, all in this process.
    paper = paper_scenario("pd")
    ours_t, res = best_of(lambda: simulate(paper, log_every=0), args.repeats)
    ours_rate = round(res.t_end / paper.step) / ours_t.best
    report.add(
        "rotorsmc, 100 s paper run (PD): steps per second",
        ours_rate,
        "steps/s",
        f"best {ours_t.best * 1e3:.1f} ms of {len(ours_t)}",
    )
    circle = rotorsmc_circle(args.duration)
    circ_t, circ = best_of(lambda: simulate(circle, log_every=0), args.repeats)
    circ_rate = round(circ.t_end / circle.step) / circ_t.best
    report.add(
        f"rotorsmc, {args.duration:g} s circle (PD, no disturbances): steps per second",
        circ_rate,
        "steps/s",
        f"best {circ_t.best * 1e3:.2f} ms, {circ.status}",
    )

    counted = fly_minimal(0.1, count_rhs=True)
    report.add(
        "RotorPy: right-hand-side evaluations per step (RK45)",
        counted["rhs_per_step"],
        "",
        "rotorsmc's BS3 takes 3",
    )
    env_runs = [fly_environment(args.duration) for _ in range(max(args.rotorpy_repeats, 1))]
    env = min(env_runs, key=lambda r: r["wall"])
    env_rate = env["steps"] / env["wall"]
    report.add(
        f"RotorPy Environment.run, {args.duration:g} s circle: steps per second",
        env_rate,
        "steps/s",
        f"{env['steps']} steps in {env['wall']:.1f} s (best of "
        f"{len(env_runs)}), {env['exit']}, max position error "
        f"{env['max_error']:.3f} m",
    )
    mini_runs = [fly_minimal(args.duration) for _ in range(max(args.rotorpy_repeats, 1))]
    mini = min(mini_runs, key=lambda r: r["wall"])
    mini_rate = mini["steps"] / mini["wall"]
    report.add(
        f"RotorPy minimal loop (no sensors), {args.duration:g} s: steps per second",
        mini_rate,
        "steps/s",
        f"{mini['steps']} steps in {mini['wall']:.1f} s, final "
        f"position error {mini['error']:.3f} m",
    )
    report.add(
        "ratio rotorsmc (paper run) / RotorPy Environment.run",
        ours_rate / env_rate,
        "x",
        "steps per second, same process, different vehicles",
    )
    report.add("ratio rotorsmc (paper run) / RotorPy minimal loop", ours_rate / mini_rate, "x")
    report.add("ratio rotorsmc (circle) / RotorPy Environment.run", circ_rate / env_rate, "x")
    report.write(args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
