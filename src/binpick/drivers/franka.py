"""A Franka arm and hand as a :class:`~binpick.cell.Cell`, over ``franky`` (extra ``franka``).

``franky`` (the robot library by the paper's first author) speaks libfranka's network protocol, so
the same driver runs a real FR3/Panda or ``franky-sim`` on localhost.  Each grasp is the paper's
primitive as :func:`binpick.planner.waypoints.robot_waypoints` gives it, in the robot's base frame:
move free to the pre-grasp and open the hand to the primitive's width, approach linearly (stopping
on a contact force along the approach), close with the hand's grasp command, lift, retreat above the
rim, then (when the hand holds something) move to the place pose and open.  The reward is whether
the hand still holds an object after the lift (its width above ``empty_width``).

The robot's end-effector frame must be the TCP between the fingertips (Franka Desk's default for
the Franka Hand): it is the grasp frame turned so that its z is the approach and y the jaws.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..cell.protocol import GraspCommand, GraspOutcome
from ..errors import UsageError
from ..geometry import as_transform, make_transform
from ..gripper import Gripper
from ..gripper.presets import gripper_preset
from ..planner.waypoints import WaypointConfig, robot_waypoints
from ..workspace import Bin
from .fr3 import FLANGE_TO_TCP, R_GRASP_TCP, REACH, SHOULDER

__all__ = ["FrankaCell", "FrankaSettings", "R_GRASP_FLANGE_TCP", "reach_problem", "from_env"]

R_GRASP_FLANGE_TCP = R_GRASP_TCP
"""The Franka TCP's axes in the grasp frame (:data:`binpick.drivers.fr3.R_GRASP_TCP`)."""


@dataclass(frozen=True)
class FrankaSettings:
    """How the arm moves around a grasp (the waypoints' lengths, the hand's speed and force)."""

    waypoints: WaypointConfig = field(default_factory=WaypointConfig)
    dynamics_factor: float = 0.2
    """Share of the robot's velocity, acceleration and jerk limits its motions use (franky)."""
    contact_force: float = 8.0
    """The approach stops where the force along it exceeds this [N]."""
    empty_width: float = 0.003
    """A closed hand narrower than this [m] holds nothing."""
    arm_model: bool = True
    """Check each grasp with the arm's IK and collision model (:mod:`binpick.drivers.reach`) before
    moving, where mink and franky-sim's FR3 model are installed; else the reach sphere only."""
    T_base_place: np.ndarray | None = None
    """(4, 4) pose of the grasp frame, in the base, to drop a held object at (None: where the retreat ends)."""


class FrankaCell:
    """A Franka cell at ``host`` (see the module docstring).

    ``camera()`` returns the cell's current :class:`~binpick.frame.RGBDFrame` (the user's camera
    driver); ``T_base_world`` (4, 4) places the bin's world in the robot's base frame (``binpick
    calibrate``'s ``base_pose.json``).
    """

    def __init__(self, host: str, camera, bin: Bin, T_base_world, gripper: Gripper | None = None, settings=None):
        try:
            import franky
        except ImportError:
            raise UsageError("a Franka cell needs franky: pip install 'binpick[franka]'") from None
        self.franky, self.camera, self.bin = franky, camera, bin
        self.gripper = gripper or gripper_preset("franka-hand")
        self.T_base_world = as_transform(T_base_world, "T_base_world")
        self.settings = settings or FrankaSettings()
        self.robot = franky.Robot(host, realtime_config=franky.RealtimeConfig.Ignore)
        self.robot.relative_dynamics_factor = self.settings.dynamics_factor
        self.hand = franky.Gripper(host)
        self.reach = _arm_reach(bin, self.T_base_world) if self.settings.arm_model else None

    def reset(self, seed: int | None = None) -> None:
        """A real bin cannot be refilled by a seed: nothing to do (the number of objects is unknown)."""
        return None

    def observe(self):
        return self.camera()

    def remaining(self) -> int | None:
        return None

    def execute(self, command: GraspCommand) -> GraspOutcome:
        """Run the primitive for ``command``; a motion the robot refuses (out of reach, a reflex) is
        a failed grasp whose ``details["error"]`` says why, after the robot's errors are reset."""
        started = time.perf_counter()
        poses = {
            w["name"]: np.array(w["T_base"])
            for w in robot_waypoints(command, self.T_base_world, self.bin, self.settings.waypoints)["waypoints"]
        }
        problem = reach_problem(poses) or (self.reach.problem(list(poses.values())) if self.reach else None)
        if problem:  # refused before the arm moves: franky would drive towards the pose regardless
            return GraspOutcome(0, 0.0, duration=time.perf_counter() - started, details={"error": problem})
        try:
            width, reached = self._pick(poses, command.width)
        except (
            self.franky.Exception,
            self.franky.GripperException,
            RuntimeError,
        ) as error:  # RuntimeError: its planner
            self.robot.recover_from_errors()
            details = {"error": f"{type(error).__name__}: {error}".splitlines()[0]}
            return GraspOutcome(0, 0.0, duration=time.perf_counter() - started, details=details)
        held = width > self.settings.empty_width
        details = {"T_base_tcp_at_grasp": reached.tolist()}
        return GraspOutcome(int(held), float(width), duration=time.perf_counter() - started, details=details)

    def _pick(self, poses: dict[str, np.ndarray], opening: float) -> tuple[float, np.ndarray]:
        """(the hand's width after the lift [m], the TCP pose (4, 4) where the approach stopped)."""
        franky, config = self.franky, self.settings.waypoints
        self._move(poses["pre_grasp"])
        self.hand.move(min(opening, self.gripper.max_stroke), config.speed)
        approach = self._motion(poses["grasp"])
        stop = franky.CartesianPoseReaction(
            franky.Measure.FORCE_Z > self.settings.contact_force, franky.CartesianStopMotion()
        )
        approach.add_reaction(stop)
        self.robot.move(approach)
        reached = np.array(self.robot.current_cartesian_state.pose.end_effector_pose.matrix)
        self.hand.grasp(0.0, config.speed, config.force, epsilon_outer=1.0)
        self._move(poses["lift"])
        if not np.allclose(poses["retreat"], poses["lift"], atol=1e-4):  # a motion of length 0 fails to plan
            self._move(poses["retreat"])
        width = float(self.hand.width)
        if width > self.settings.empty_width and self.settings.T_base_place is not None:
            self._move(
                as_transform(self.settings.T_base_place, "T_base_place")
                @ make_transform(R_GRASP_FLANGE_TCP.T, np.zeros(3))
            )
        self.hand.move(self.gripper.max_stroke, config.speed)
        return width, reached

    def _motion(self, T_base_grasp: np.ndarray):
        T_base_tcp = T_base_grasp @ make_transform(R_GRASP_FLANGE_TCP, np.zeros(3))
        return self.franky.CartesianMotion(self.franky.Affine(T_base_tcp), self.franky.ReferenceType.Absolute)

    def _move(self, T_base_grasp: np.ndarray) -> None:
        self.robot.move(self._motion(T_base_grasp))


def reach_problem(poses: dict[str, np.ndarray]) -> str | None:
    """Why the arm cannot reach one of the grasp-frame ``poses`` (name -> (4, 4) in the base frame),
    or None: its flange would lie beyond :data:`REACH` from the shoulder (a sphere: a fast, optimistic
    test; the joint limits can still refuse a pose inside it)."""
    for name, T_base_grasp in poses.items():
        approach = -T_base_grasp[:3, 2]  # the grasp frame's -z
        flange = T_base_grasp[:3, 3] - FLANGE_TO_TCP * approach
        distance = float(np.linalg.norm(flange - SHOULDER))
        if distance > REACH:
            return f"unreachable: the {name} pose puts the flange {distance:.3f} m from the shoulder (reach {REACH} m)"
    return None


def _arm_reach(bin: Bin, T_base_world: np.ndarray):
    """The FR3's IK and collision check beside ``bin``, or None where mink or its model is missing."""
    from .reach import ArmReach

    try:
        return ArmReach("fr3", bin, T_base_world)
    except UsageError:
        return None


def from_env() -> FrankaCell:
    """The Franka cell the environment names, for ``binpick learn --cell binpick.drivers.franka:from_env``:
    ``$BINPICK_FRANKA_HOST`` (the robot's address), ``$BINPICK_CAMERA`` (``module:function`` returning
    the camera: a callable that gives the current :class:`~binpick.frame.RGBDFrame`),
    ``$BINPICK_BIN`` (``bin.json``) and ``$BINPICK_BASE_POSE`` (``base_pose.json``, ``T_base_world``)."""
    import os

    from .. import config as config_io
    from ..cell.source import cell_factory
    from ..frame import read_transform

    names = ("BINPICK_FRANKA_HOST", "BINPICK_CAMERA", "BINPICK_BIN", "BINPICK_BASE_POSE")
    missing = [name for name in names if not os.environ.get(name)]
    if missing:
        raise UsageError(f"a Franka cell from the environment needs {', '.join(missing)} (binpick.drivers.franka)")
    host, camera, bin_file, base_file = (os.environ[name] for name in names)
    base = read_transform(base_file, "T_base_world", "robot base pose", "world-to-base")
    return FrankaCell(host, cell_factory(camera)(), config_io.load(Bin, bin_file), base)
