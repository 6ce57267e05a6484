"""The ``radhar ros`` commands: ``assist``, ``sim`` and ``bag2log`` (imported when they run)."""

from __future__ import annotations

import argparse
import importlib
from typing import Any

__all__ = ["add_cli"]

#: name -> (module, one-line help)
COMMANDS = {
    "assist": (
        "radhar.ros.assist_node",
        (
            "run the assistance as the ROS 2 node radhar_assist (scan, odom, joy in; cmd_vel out); "
            "ROS arguments after --ros-args"
        ),
    ),
    "sim": (
        "radhar.ros.sim_node",
        "run a scenario as a ROS 2 chair: scanners, odometry and /clock out, driven from cmd_vel",
    ),
    "bag2log": (
        "radhar.ros.bag",
        "convert a rosbag2 (MCAP) of scan, odom and joy into a calibration log for radhar learn",
    ),
}


def _run(name: str) -> Any:
    module_name, _ = COMMANDS[name]

    def run(args: argparse.Namespace) -> int:
        module = importlib.import_module(module_name)
        return int(module.main(args.rest) or 0)

    return run


def add_cli(subparsers: Any) -> argparse.ArgumentParser:
    """Adds ``ros`` and its commands to `subparsers` (from ``parser.add_subparsers()``);
    each command's own options are parsed when it runs (everything after its name)."""
    p: argparse.ArgumentParser = subparsers.add_parser(
        "ros",
        help="radhar on ROS 2: the assistance node, the simulator as a chair, bags to calibration logs",
        description="ROS 2 commands (need 'pip install radhar[ros]'). Topic names are relative: "
        "remap them with --ros-args -r scan:=/front/scan.",
    )
    commands = p.add_subparsers(title="ros commands", metavar="COMMAND")

    def missing(args: argparse.Namespace) -> int:
        from radhar.cli import UsageError

        raise UsageError(f"give a command: {', '.join(COMMANDS)} (see 'radhar ros --help')")

    p.set_defaults(handler=missing)
    for name, (_, help_text) in COMMANDS.items():
        q = commands.add_parser(name, help=help_text, add_help=False)
        q.set_defaults(handler=_run(name), takes_rest=True)
    return p
