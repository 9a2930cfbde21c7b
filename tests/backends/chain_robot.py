"""Robots of N servos on one bus for the many-servo tests: a vertical chain of N yaw joints (MJCF + robot file).

Every joint turns about +z and every link is offset along +z, so gravity puts no torque on any joint whatever
the pose: the servos' load is their own inertia only, and a 20-servo chain of small servos never trips Overload.
The first half are XM430-W350, the rest XL330-M288 (both support Fast Sync Read and current-based position),
IDs 1..N in chain order, joints ``j01``..``jNN`` with actuators ``j01_act``.. (names that differ, as in
third-party models).
"""

from __future__ import annotations

from pathlib import Path

#: Per-model MJCF actuator and joint parameters (kp and force range from the stall torque, as sim/arm.xml does).
_CLASSES = {
    "XM430-W350": ('damping="0.85" armature="0.01"', 'kp="18.9" forcerange="-4.1 4.1"'),
    "XL330-M288": ('damping="0.11" armature="0.002"', 'kp="2.4" forcerange="-0.52 0.52"'),
}
#: Joint range (rad) in the model; the robot file's limits sit 5 degrees inside.
RANGE_RAD = 2.6


def servo_model(index: int, n: int) -> str:
    """XM430-W350 for the first half of the chain, XL330-M288 for the rest."""
    return "XM430-W350" if index < (n + 1) // 2 else "XL330-M288"


def joint_name(index: int) -> str:
    """``j01`` for index 0."""
    return f"j{index + 1:02d}"


def chain_mjcf(n: int) -> str:
    """An MJCF chain of ``n`` hinge joints about +z, each link 2 cm tall, actuators ``<joint>_act``."""
    bodies = []
    close = []
    for i in range(n):
        model = servo_model(i, n)
        cls = "xm" if model == "XM430-W350" else "xl"
        name = joint_name(i)
        pos = "0 0 0.03" if i == 0 else "0 0 0.02"
        bodies.append(
            f'<body name="link{i + 1}" pos="{pos}"><joint name="{name}" class="{cls}" axis="0 0 1" '
            f'range="-{RANGE_RAD} {RANGE_RAD}"/><geom type="box" size="0.02 0.005 0.008" mass="0.03"/>'
        )
        close.append("</body>")
    actuators = "\n    ".join(
        f'<position name="{joint_name(i)}_act" joint="{joint_name(i)}" '
        f'class="{"xm" if servo_model(i, n) == "XM430-W350" else "xl"}"/>'
        for i in range(n)
    )
    xm_joint, xm_act = _CLASSES["XM430-W350"]
    xl_joint, xl_act = _CLASSES["XL330-M288"]
    return f"""<mujoco model="chain{n}">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast"/>
  <default>
    <geom contype="0" conaffinity="0"/>
    <default class="xm"><joint {xm_joint}/><position {xm_act} inheritrange="1"/></default>
    <default class="xl"><joint {xl_joint}/><position {xl_act} inheritrange="1"/></default>
  </default>
  <worldbody>
    {"".join(bodies)}{"".join(close)}
  </worldbody>
  <actuator>
    {actuators}
  </actuator>
</mujoco>
"""


def chain_robot_yaml(n: int, model_file: str) -> str:
    """The robot file of the ``n``-joint chain (degrees; IDs 1..n; watchdog 100 ms, Fast Sync Read on)."""
    limit = round(RANGE_RAD * 180 / 3.141592653589793 - 5, 1)
    lines = [
        f"# {n} yaw joints in a vertical chain (tests/backends/chain_robot.py); no gravity load on any joint.",
        "version: 1",
        f"name: chain{n}",
        f"model: {model_file}",
        "units: deg",
        "bus:",
        "  port: /dev/ttyUSB0",
        "  baud: 1000000",
        "  watchdog_ms: 100",
        "  on_fault: hold",
        "joints:",
    ]
    for i in range(n):
        name = joint_name(i)
        lines += [
            f"  {name}:",
            f"    actuator: {name}_act",
            f"    limits: {{lower: -{limit}, upper: {limit}, velocity: 180, acceleration: 1000}}",
            "    home: 0",
            "    lag_s: 0.04",
            f"    servo: {{id: {i + 1}, model: {servo_model(i, n)}, offset: 0, direction: 1}}",
        ]
    return "\n".join(lines) + "\n"


def write_chain_robot(folder: Path, n: int) -> Path:
    """Write ``chain<n>.xml`` and ``chain<n>.yaml`` into ``folder``; return the robot file's path."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"chain{n}.xml").write_text(chain_mjcf(n))
    robot = folder / f"chain{n}.yaml"
    robot.write_text(chain_robot_yaml(n, f"chain{n}.xml"))
    return robot


def amplitude_deg(index: int) -> float:
    """How far joint ``index`` swings in the test motions (20..40 degrees, different per joint)."""
    return 20.0 + 5.0 * (index % 5)


def hand_yaml(n: int, duration_s: float = 3.5) -> str:
    """A scripted hand for ``n`` joints: each swings to +A, -A and back to 0 (A from :func:`amplitude_deg`)."""
    lines = ["version: 1", "units: deg", "tracks:"]
    for i in range(n):
        a = amplitude_deg(i)
        lines += [
            f"  {joint_name(i)}:",
            f"    keys: [[0, 0], [0.8, {a}], [1.8, {-a}], [2.6, 0], [{duration_s}, 0]]",
        ]
    return "\n".join(lines) + "\n"


def animation_yaml(n: int) -> str:
    """A short animation for ``n`` joints: 0 -> +A (held) -> 0, ending at rest (A from :func:`amplitude_deg`)."""
    lines = ["version: 1", "units: deg", "tracks:"]
    for i in range(n):
        a = amplitude_deg(i)
        lines += [f"  {joint_name(i)}:", f"    keys: [[0, 0], [1.0, {a}], [1.6, {a}], [2.6, 0], [3.2, 0]]"]
    return "\n".join(lines) + "\n"
