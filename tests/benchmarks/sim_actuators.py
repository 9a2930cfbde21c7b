"""Cost of the sim's PD for <motor> actuators, beside MuJoCo's own <position kp kv> servo, on the 20-joint humanoid.

The sim drives a ``<motor>`` with the robot file's ``gains`` by rewriting the actuator once at load into an
affine position servo, so MuJoCo computes the PD in C at every physics step and no Python runs per step. The
reference is the same model with ``<position kp="40" kv="1">`` actuators (what MuJoCo itself offers). Printed per
base mode (``floating``, ``fixed``): microseconds per :meth:`SimBackend.send` (one 10 ms tick = 5 physics steps
of 2 ms; best of ``--repeat`` interleaved runs), ours vs the reference, their ratio, and the largest joint difference between the two trajectories
(they should be identical). Also the one-off cost of loading the model (``load_model``: parse, compile, and for
``base: fixed`` the MjSpec edit and a second compile) against a plain ``MjModel.from_xml_path``.

Run: ``python tests/benchmarks/sim_actuators.py [--ticks N] [--repeat N] [--quick] [--json FILE]``. Ratios printed in one run are comparable
on a shared machine; absolute figures vary with its load. ``--quick``: 100 ticks, one run of each.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np
from figures import Report, add_options, print_figures

from player.kinematics import load_model
from player.robot import Robot, load_robot
from sim.backend import SimBackend

DATA = Path(__file__).parents[1] / "sim" / "data"


def position_twin(robot: Robot, folder: Path) -> Robot:
    """The same robot on a copy of its model whose motors are <position kp kv> servos, without gains."""
    text = Path(robot.model_path).read_text()
    text = text.replace('<motor ctrlrange="-60 60"/>', '<position kp="40" kv="1" forcerange="-60 60"/>')
    text = text.replace("<motor name=", "<position name=")
    model = folder / "humanoid20_position.xml"
    model.write_text(text)
    joints = tuple(dataclasses.replace(j, gains=None) for j in robot.joints)
    return dataclasses.replace(robot, model_path=model, joints=joints)


def run(robot: Robot, ticks: int) -> tuple[float, np.ndarray]:
    """Microseconds per send of a slow sine on every joint, and the measured joint positions."""
    home = np.array(robot.home)
    t = np.arange(ticks)[:, None] * 0.01
    commands = home + 0.2 * np.sin(2 * math.pi * 0.5 * t + np.arange(len(home)))
    measured = np.empty_like(commands)
    with SimBackend(robot) as backend:
        start = time.perf_counter()
        for i, command in enumerate(commands.tolist()):
            backend.send(command)
            measured[i] = backend.read().positions
        elapsed = time.perf_counter() - start
    return elapsed / ticks * 1e6, measured


def load_time_ms(function, repeat: int = 5) -> float:
    """Best of ``repeat`` (ms)."""
    best = math.inf
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        best = min(best, time.perf_counter() - start)
    return best * 1e3


def main() -> None:
    """Print ours vs MuJoCo's own position servo, per base mode."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=1000, help="10 ms ticks per run (default 1000)")
    parser.add_argument("--repeat", type=int, default=5, help="runs of each, best kept (default 5)")
    add_options(parser)
    args = parser.parse_args()
    if args.quick:
        args.ticks, args.repeat = 100, 1
    report = Report("sim_actuators", args.quick)
    print(f"{'base':9} {'ours us/tick':>12} {'<position> us/tick':>18} {'ratio':>6} {'max |dq| rad':>12}")
    with tempfile.TemporaryDirectory() as tmp:
        for base in ("floating", "fixed"):
            ours = load_robot(DATA / f"humanoid20_{base}.yaml")
            reference = position_twin(ours, Path(tmp))
            run(ours, 50)  # warm up
            ours_us, ref_us = math.inf, math.inf
            for _ in range(
                args.repeat
            ):  # interleaved, best of each: the least disturbed by the machine's load
                us, ours_q = run(ours, args.ticks)
                ours_us = min(ours_us, us)
                us, ref_q = run(reference, args.ticks)
                ref_us = min(ref_us, us)
            worst = float(np.max(np.abs(ours_q - ref_q)))
            print(f"{base:9} {ours_us:12.1f} {ref_us:18.1f} {ours_us / ref_us:6.2f} {worst:12.3g}")
            report.add(
                f"send, <motor> + gains, {base} base", ours_us, "us/tick", reference=("<position>", ref_us)
            )
            report.add(f"trajectory difference, {base} base", worst, "rad")
        for base in ("floating", "fixed"):
            robot = load_robot(DATA / f"humanoid20_{base}.yaml")
            repeat = 1 if args.quick else 5
            ours_ms = load_time_ms(lambda robot=robot: load_model(robot), repeat)
            plain_ms = load_time_ms(
                lambda robot=robot: mujoco.MjModel.from_xml_path(str(robot.model_path)), repeat
            )
            print(
                f"load_model ({base}): {ours_ms:.2f} ms vs from_xml_path {plain_ms:.2f} ms, ratio {ours_ms / plain_ms:.2f}"
            )
            report.add(
                f"load_model, {base} base", ours_ms, "ms", reference=("MjModel.from_xml_path", plain_ms)
            )
    print()
    print_figures(report)
    report.write(args.json)


if __name__ == "__main__":
    main()
