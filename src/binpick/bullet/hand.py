"""A free-floating parallel-jaw gripper in PyBullet, built from a :class:`~binpick.gripper.Gripper`.

The palm is the base (a box of ``palm_half_length`` x ``palm_half_depth`` x ``palm_height``); two
finger links (boxes ``finger_thickness`` x ``finger_width`` x ``finger_length``) slide on prismatic
joints along the palm's x axis.  The hand is held by a fixed constraint that follows its target
pose, as a robot's arm would, with a force limit (contacts can stop it); the fingers close under
position control with the gripper's force.  Frames as in :mod:`binpick.geometry`: the grasp frame
is the TCP between the fingertips, jaws along x, palm towards +z.
"""

from __future__ import annotations

import numpy as np

from ..geometry import make_transform, quaternion_from_matrix
from ..gripper import Gripper

__all__ = ["BulletHand"]

_ARM_FORCE = 500.0  # [N] the constraint that carries the hand (a robot arm is stiff)


def _xyzw(rotation: np.ndarray) -> list[float]:
    """PyBullet's (x, y, z, w) quaternion of a (3, 3) rotation (binpick writes w first)."""
    w, x, y, z = quaternion_from_matrix(rotation)
    return [x, y, z, w]


class BulletHand:
    """The gripper in one PyBullet client (see the module docstring)."""

    def __init__(self, bullet, client: int, gripper: Gripper, grip_force: float = 30.0):
        self.p, self.client, self.gripper, self.grip_force = bullet, client, gripper, grip_force
        g = gripper
        palm = bullet.createCollisionShape(
            bullet.GEOM_BOX,
            halfExtents=[g.palm_half_length, g.palm_half_depth, 0.5 * g.palm_height],
            physicsClientId=client,
        )
        finger = bullet.createCollisionShape(
            bullet.GEOM_BOX,
            halfExtents=[0.5 * g.finger_thickness, 0.5 * g.finger_width, 0.5 * g.finger_length],
            physicsClientId=client,
        )
        below = -(0.5 * g.palm_height + 0.5 * g.finger_length)  # finger centres below the palm's centre
        self.tcp_below_palm = 0.5 * g.palm_height + g.finger_length
        """[m] The TCP (between the fingertips) lies this far below the palm's centre, along -z."""
        self.body = bullet.createMultiBody(
            baseMass=1.0,
            baseCollisionShapeIndex=palm,
            basePosition=[0.0, 0.0, 2.0],
            linkMasses=[0.1, 0.1],
            linkCollisionShapeIndices=[finger, finger],
            linkVisualShapeIndices=[-1, -1],
            linkPositions=[[0.0, 0.0, below], [0.0, 0.0, below]],
            linkOrientations=[[0, 0, 0, 1], [0, 0, 0, 1]],
            linkInertialFramePositions=[[0, 0, 0], [0, 0, 0]],
            linkInertialFrameOrientations=[[0, 0, 0, 1], [0, 0, 0, 1]],
            linkParentIndices=[0, 0],
            linkJointTypes=[bullet.JOINT_PRISMATIC, bullet.JOINT_PRISMATIC],
            linkJointAxis=[[1, 0, 0], [-1, 0, 0]],
            physicsClientId=client,
        )
        for link in (-1, 0, 1):
            bullet.changeDynamics(self.body, link, lateralFriction=1.0, physicsClientId=client)
        self.arm = bullet.createConstraint(
            self.body, -1, -1, -1, bullet.JOINT_FIXED, [0, 0, 0], [0, 0, 0], [0, 0, 2.0], physicsClientId=client
        )

    def palm_pose(self, T_world_grasp: np.ndarray) -> tuple[list[float], list[float]]:
        """(position, xyzw quaternion) of the palm's centre for the grasp frame ``T_world_grasp`` (4, 4)."""
        palm = T_world_grasp @ make_transform(np.eye(3), (0.0, 0.0, self.tcp_below_palm))
        return list(palm[:3, 3]), _xyzw(palm[:3, :3])

    def place(self, T_world_grasp: np.ndarray, opening: float) -> None:
        """Teleport the hand to ``T_world_grasp`` with the jaws ``opening`` [m] apart (no physics)."""
        position, orientation = self.palm_pose(T_world_grasp)
        self.p.resetBasePositionAndOrientation(self.body, position, orientation, physicsClientId=self.client)
        self.p.resetBaseVelocity(self.body, [0, 0, 0], [0, 0, 0], physicsClientId=self.client)
        for joint in (0, 1):
            self.p.resetJointState(self.body, joint, self._joint(opening), physicsClientId=self.client)
        self.hold_fingers(opening)
        self.move(T_world_grasp)

    def move(self, T_world_grasp: np.ndarray) -> None:
        """Let the arm's constraint pull the hand towards ``T_world_grasp`` (the physics steps do it)."""
        position, orientation = self.palm_pose(T_world_grasp)
        self.p.changeConstraint(self.arm, position, orientation, maxForce=_ARM_FORCE, physicsClientId=self.client)

    def hold_fingers(self, opening: float, force: float = 200.0) -> None:
        """Drive both fingers to the jaws ``opening`` [m] apart with at most ``force`` [N] each."""
        for joint in (0, 1):
            self.p.setJointMotorControl2(
                self.body, joint, self.p.POSITION_CONTROL, targetPosition=self._joint(opening), force=force,
                physicsClientId=self.client,
            )  # fmt: skip

    def close(self) -> None:
        """Close the jaws with the gripper's force (they stop on what they hold)."""
        self.hold_fingers(0.0, self.grip_force)

    def opening(self) -> float:
        """[m] The distance between the jaws' inner faces now."""
        joints = [self.p.getJointState(self.body, j, physicsClientId=self.client)[0] for j in (0, 1)]
        return float(sum(joints) - self.gripper.finger_thickness)

    def park(self) -> None:
        """Out of the way, far above the table."""
        self.place(make_transform(np.eye(3), (0.0, 0.0, 2.0)), self.gripper.max_stroke)

    def _joint(self, opening: float) -> float:
        """The prismatic joint position of a finger for the jaws ``opening`` [m] apart."""
        return 0.5 * opening + 0.5 * self.gripper.finger_thickness
