"""`player robot`: work on robot files; `player robot init` drafts one from an MJCF model."""

from __future__ import annotations

import argparse
import shlex
import sys

from player.cli import check_output, common_options
from player.errors import InputError

EPILOG = """\
commands:
  init    draft a commented robot file from any MJCF model

examples:
  player robot init my_arm/scene.xml --out my_arm.yaml
  player robot init --help
"""

INIT_EPILOG = """\
examples:
  player robot init tests/robots/five_joint/model.xml --out five_joint.yaml
  player robot init humanoid.xml --out humanoid.yaml --margin 10 --ids 11 --force

What it writes (every rule is repeated in the file's comments):
  joints        every hinge or slide joint driven by a <position> actuator, a <general> position servo
                (biasprm = 0 -kp -kv) or a torque <motor>/<general>; `actuator:` where its name differs
                from the joint's; slide joints get `type: slide` and `units: mm`
  limits        the joint's range, --margin inside at each end (degrees; the same number in mm for a
                slide joint, at most 10 % of the range at one end)
  velocity      half the no-load speed (force range / joint damping)
  acceleration  a quarter of (force range - gravity at home) / effective inertia at home, at most
                velocity / 0.1 s; conservative defaults, said so, where the model gives no force range
  home          the keyframe named `home`, else the model's qpos0
  servo         IDs from --ids in joint order; the model is the smallest Dynamixel whose stall torque
                covers the force range (a slide joint: a rack on a 10 mm pinion)
  gains         {kp, kd} for torque actuators (the sim's PD): kp = force range / 0.2 rad, kd critical
  comments      sites (pose-track candidates), joints left out (mimic fingers tied by <equality>,
                joints without an actuator), the free joint (`base: floating`, or `base: fixed`)

lag_s is left out: `player calibrate` measures it. Then:
  player check ANIM --robot ROBOT.yaml          every refusal play would give, before anything moves
  player play ANIM --robot ROBOT.yaml --backend sim
exit status: 0 written, 2 bad input (no model, nothing to drive, an existing --out without --force).
"""


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the `robot` command and its subcommands."""
    parser = subparsers.add_parser(
        "robot",
        parents=[common_options()],
        help="work on robot files (`robot init` drafts one from an MJCF model)",
        description="Work on robot description files.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.set_defaults(run=lambda _args: _usage(parser))
    commands = parser.add_subparsers(dest="robot_command", metavar="COMMAND", parser_class=type(parser))
    init = commands.add_parser(
        "init",
        parents=[common_options()],
        help="draft a commented robot file from an MJCF model",
        description=(
            "Draft a version-1 robot file from an MJCF model: its driven joints with limits, home, servo IDs\n"
            "and models chosen by stated rules, each said in a comment. Read and edit it before it drives real\n"
            "servos."
        ),
        epilog=INIT_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    init.add_argument("model", metavar="MODEL.xml", help="the MJCF file (a scene or the robot alone)")
    init.add_argument("--out", metavar="ROBOT.yaml", required=True, help="the robot file to write")
    init.add_argument(
        "--margin",
        metavar="DEG",
        type=float,
        default=5.0,
        help="how far inside each joint's range the limits sit, degrees (mm for a slide joint; at most 10 %% of "
        "the range; default 5)",
    )
    init.add_argument(
        "--ids",
        metavar="START",
        type=int,
        default=1,
        help="the first servo ID; the others follow (default 1)",
    )
    init.add_argument("--force", action="store_true", help="replace --out if it exists")
    init.set_defaults(run=run_init)


def _usage(parser: argparse.ArgumentParser) -> int:
    parser.print_help(sys.stderr)
    return 2


def run_init(args: argparse.Namespace) -> int:
    """Run `player robot init`."""
    from player.files import write_text_atomic
    from player.kinematics.robot_draft import DraftRules, draft_robot
    from player.kinematics.robot_draft_yaml import format_robot_draft

    if not args.margin >= 0.0:
        raise InputError(f"expected 0 or more degrees, found {args.margin:g}", field="--margin")
    if not 0 <= args.ids <= 252:
        raise InputError(f"expected a servo ID from 0 to 252, found {args.ids}", field="--ids")
    check_output(args.out, "--out", reads=[args.model], force=bool(args.force))
    draft = draft_robot(args.model, DraftRules(margin_deg=args.margin, first_id=args.ids))
    last_id = draft.joints[-1].servo_id
    if last_id > 252:
        raise InputError(
            f"{len(draft.joints)} servos from ID {args.ids} end at {last_id}, beyond 252", field="--ids"
        )
    command = shlex.join(
        [
            "player",
            "robot",
            "init",
            args.model,
            "--out",
            args.out,
            "--margin",
            f"{args.margin:g}",
            "--ids",
            str(args.ids),
        ]
    )
    write_text_atomic(args.out, format_robot_draft(draft, args.out, command))
    print(f"wrote {args.out}: {len(draft.joints)} joints ({', '.join(j.name for j in draft.joints)})")
    for joint in draft.undriven:
        print(f"  not driven: {joint.name}: {joint.reason}")
    for actuator in draft.unused_actuators:
        print(f"  actuator not used: {actuator.name}: {actuator.reason}")
    if draft.free_joint is not None:
        print(f"  free joint {draft.free_joint}: base: floating (base: fixed holds it at home in the sim)")
    for name in draft.scenery:
        print(f"  free joint {name}: scenery (its body carries none of the robot's joints)")
    print(f"next: read and edit it, then `player check ANIM --robot {args.out}`")
    return 0
