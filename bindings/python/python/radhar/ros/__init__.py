"""radhar on ROS 2: the assistance as a node, the simulator as a chair, bags as calibration logs.

* ``radhar ros assist`` (:mod:`radhar.ros.assist_node`): the node ``radhar_assist`` around
  :class:`radhar.Assistance`: ``scan`` (one or more scanners), ``odom`` and ``joy`` in;
  ``cmd_vel``, ``haptic_force``, ``plan``, ``reach``, ``limit`` and ``/diagnostics`` out;
  a braking ramp to zero when an input goes silent.
* ``radhar ros sim SCENARIO`` (:mod:`radhar.ros.sim_node`): a scenario as a ROS 2 chair:
  its scanners, odometry and ``/clock`` out, driven from ``cmd_vel``, with a driver model
  (or a person's ``joy``) on ``joy``.
* ``radhar ros bag2log BAG OUT`` (:mod:`radhar.ros.bag`): a rosbag2 (MCAP) of ``scan``,
  ``odom`` and ``joy`` as a calibration log that ``radhar learn`` fits a driver to.

Everything here but the message conversions needs ROS 2 Jazzy's Python packages
(``pip install 'radhar[ros]'``); they are imported when a command runs, so that the rest
of radhar works without them. :class:`ParameterError` is raised for a setting that is
misspelt, of the wrong type or out of range, naming the parameter.
"""

from __future__ import annotations

__all__ = ["ParameterError", "RosUnavailableError", "require_ros"]


class ParameterError(ValueError):
    """A node's ROS parameter (or a command's option) is unknown, of the wrong type or out
    of range; ``name`` is the parameter."""

    def __init__(self, name: str, message: str) -> None:
        super().__init__(f"parameter {name!r}: {message}")
        self.name = name


class RosUnavailableError(ImportError):
    """ROS 2's Python packages (rclpy and the message packages) are not installed."""


def require_ros() -> None:
    """Imports rclpy, or raises :class:`RosUnavailableError` saying what to install."""
    try:
        import rclpy  # noqa: F401
    except ImportError as e:
        raise RosUnavailableError(
            f"radhar's ROS 2 commands need ROS 2 Jazzy's Python packages ({e}): pip install 'radhar[ros]'"
        ) from e
