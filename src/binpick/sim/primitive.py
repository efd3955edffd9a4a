"""The paper's grasp primitive in physics (Sec. III-B, steps 4-6), as run by :class:`~binpick.sim.world.SimCell`.

:class:`GraspPrimitive` holds the steps of ``SimCell.execute`` (see :mod:`binpick.sim.world` for
what each does): the approach to a pre-grasp pose and along the grasp's -z to the target or a force
stop, closing and lifting, judging what is held, and the release into the filing bin.  It works on
the cell's MuJoCo model and data (``model``, ``data``, ``config``, ``state``) and the indices the
cell keeps of the hand, fingers and objects.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import mujoco
import numpy as np

from ..cell import GraspCommand, GraspOutcome
from ..geometry import make_transform, quaternion_from_matrix

__all__ = ["GraspPrimitive"]


@dataclass(frozen=True)
class _Approach:
    """Where the approach of a grasp ended and what it met on the way."""

    stopped: np.ndarray
    """(3,) world position [m] of the grasp frame after the approach (and the retract after a force stop)."""
    touched: set
    """Kinds of geometry the gripper touched on the way in (wall, floor, object, table)."""
    stop_height: float
    """Distance [m] from the commanded grasp to where the approach stopped (0: reached it)."""
    orientation_error: float
    """Angle [rad] between the commanded and the actual hand orientation at the stop."""
    hand_pose: np.ndarray
    """(4, 4) hand pose in the world at the stop."""
    problem: str | None
    """The physics problem seen so far, or None."""


class GraspPrimitive:
    """The primitive's steps on a simulated cell (a base of :class:`~binpick.sim.world.SimCell`)."""

    def _gripper_contacts(self) -> tuple[float, set[str], set[int]]:
        """(total normal force [N] on the gripper, kinds touched by palm or finger, object indices touched
        by fingers)."""
        force = 0.0
        kinds, touched = set(), set()
        wrench = np.zeros(6)
        for k in range(self.data.ncon):
            contact = self.data.contact[k]
            g1, g2 = contact.geom1, contact.geom2
            if g1 in self._gripper_geoms and g2 not in self._gripper_geoms:
                mine, other = g1, g2
            elif g2 in self._gripper_geoms and g1 not in self._gripper_geoms:
                mine, other = g2, g1
            else:
                continue
            mujoco.mj_contactForce(self.model, self.data, k, wrench)
            force += abs(wrench[0])
            kind = self._geom_kind.get(other)
            if kind:
                kinds.add(kind)
            if kind == "object" and mine in self._finger_geoms:
                touched.add(self._object_bodies.index(self.model.geom_bodyid[other]))
        return force, kinds, touched

    def _move(
        self,
        start: np.ndarray,
        end: np.ndarray,
        rotation_quat: np.ndarray,
        speed: float,
        stop_force: float | None = None,
    ) -> tuple[np.ndarray, set[str], float]:
        """Move the mocap target linearly; returns (where it stopped, kinds touched, travelled fraction)."""
        distance = float(np.linalg.norm(end - start))
        steps = max(1, int(math.ceil(distance / (speed * self.config.timestep))))
        touched_kinds: set[str] = set()
        self.data.mocap_quat[self._target_mocap] = rotation_quat
        for step in range(1, steps + 1):
            target = start + (end - start) * (step / steps)
            self.data.mocap_pos[self._target_mocap] = target
            self._step()
            if stop_force is not None:
                force, kinds, _ = self._gripper_contacts()
                touched_kinds |= kinds
                if force > stop_force:
                    # Where the hand is, not where its target has got to: the hand follows the
                    # target through a soft weld and lags it by a few millimetres at approach
                    # speed, so a retract measured from the target would leave the fingers pressed
                    # onto what stopped them (and their closing stalled by its friction).
                    return self.hand_pose()[:3, 3], touched_kinds, step / steps
        return end.copy(), touched_kinds, 1.0

    def _hold(self, seconds: float) -> None:
        for _ in range(max(1, int(seconds / self.config.timestep))):
            self._step()

    def _pregrasp_distance(self, command: GraspCommand) -> float:
        """How far back along the approach axis the hand starts: above every object and the walls."""
        top = self.config.T_world_bin[2, 3] + self.bin.wall_height
        for i, inside in enumerate(self.state.in_pick_bin):
            if inside:
                top = max(top, self.object_position(i)[2] + self.state.objects[i].radius)
        tcp = command.T_world_grasp[:3, 3]
        axis_up = command.T_world_grasp[2, 2]  # z component of the grasp z axis (towards the palm)
        clearance = top + 0.01 - tcp[2]
        return max(0.03, clearance / max(axis_up, 0.2))

    def _enter(self, step: str) -> None:
        """Tell the carrier (an arm timing the steps, if any) that the primitive's ``step`` begins."""
        if self.carrier is not None:
            self.carrier.enter(step)

    def _pregrasp_pose(self, command: GraspCommand) -> np.ndarray:
        """(4, 4) world pose of the grasp frame where the approach starts: back along the grasp's z."""
        T = command.T_world_grasp
        return make_transform(T[:3, :3], T[:3, 3] + self._pregrasp_distance(command) * T[:3, 2])

    def _refused(self, command: GraspCommand, refusal: str, started: float) -> GraspOutcome:
        """The outcome of a grasp the carrier (an arm) cannot execute: nothing moved, a failure."""
        return GraspOutcome(
            reward=0,
            final_width=max(self.opening(), 0.0),
            object_id=None,
            collisions=(),
            stop_height=0.0,
            unstable=False,
            duration=time.perf_counter() - started,
            objects_lifted=0,
            details={"problem": None, "refused": refusal, "arm": self.carrier.report()},
        )

    def execute(self, command: GraspCommand) -> GraspOutcome:
        """Run the grasp primitive (see the module docstring): approach, close and lift, judge, release."""
        started = time.perf_counter()
        refusal = None if self.carrier is None else self.carrier.refuse(self, command)
        if refusal is not None:
            return self._refused(command, refusal, started)
        approach = self._approach(command)
        problem = approach.problem
        before = self._pick_bin_heights()
        between = self._close_and_lift(command, approach.stopped)
        problem = problem or self._unstable()
        width = self.opening()
        taken = self._lifted_object()
        held = problem is None and taken is not None and width > self.config.min_hold_width
        carried = sorted({taken, *self._raised_since(before)}) if held else []
        reward = int(held and (len(carried) == 1 or self.config.double_pick_success))
        problem = self._release(carried, problem)
        outcome = GraspOutcome(
            reward=reward if problem is None else 0,
            final_width=max(width, 0.0),  # fingers pressed into each other read a hair below 0
            object_id=self.state.objects[taken].name if (reward and taken is not None) else None,
            collisions=tuple(sorted(approach.touched)),
            stop_height=approach.stop_height,
            unstable=problem is not None,
            duration=time.perf_counter() - started,
            objects_lifted=len(carried),
            details={
                "touched_before_lift": sorted(int(i) for i in between),
                "carried": [self.state.objects[i].name for i in carried],
                "problem": problem,
                "orientation_error": approach.orientation_error,
                "T_world_hand_at_contact": approach.hand_pose.tolist(),
                **({} if self.carrier is None else {"arm": self.carrier.report()}),
            },
        )
        if problem is not None:
            self.reset(self.state.seed, len(self.state.objects))
        return outcome

    def _approach(self, command: GraspCommand) -> _Approach:
        """Steps 1-2: pre-grasp pose above everything, pre-shaped fingers, linear approach to the grasp
        (or to a force stop, then a retract along the approach axis)."""
        cfg = self.config
        T = command.T_world_grasp
        quat = quaternion_from_matrix(T[:3, :3])
        up = T[:3, 2]  # grasp z: from the fingertips towards the palm
        goal = T[:3, 3].copy()
        start = self._pregrasp_pose(command)
        if self.carrier is not None:
            self.carrier.travel(self, start)
        self._set_hand(start)
        pregrasp = start[:3, 3]
        self._set_fingers(command.width, teleport=True)
        mujoco.mj_forward(self.model, self.data)
        problem = self._unstable()
        self._enter("approach")
        stopped, kinds, fraction = self._move(pregrasp, goal, quat, cfg.approach_speed, cfg.contact_force_stop)
        stop_height = float(np.linalg.norm(goal - stopped))
        # How well the hand followed the commanded orientation (what a tilted grasp really did).
        actual = self.hand_pose()[:3, :3]
        tilt_error = float(np.arccos(np.clip((np.trace(T[:3, :3].T @ actual) - 1.0) / 2.0, -1.0, 1.0)))
        approach_pose = self.hand_pose()
        if fraction < 1.0:  # stopped on contact: retract a little along the approach axis
            back = stopped + cfg.retract * up
            self._move(stopped, back, quat, cfg.approach_speed)
            stopped = back
        return _Approach(stopped, kinds, stop_height, tilt_error, approach_pose, problem or self._unstable())

    def _close_and_lift(self, command: GraspCommand, stopped: np.ndarray) -> set:
        """Step 3: close with force-limited fingers, lift straight up (world z) and hold; returns the
        objects touched between the fingers before the lift."""
        cfg = self.config
        quat = quaternion_from_matrix(command.T_world_grasp[:3, :3])
        self._enter("close")
        self._set_fingers(0.0)
        # Long enough to close the pre-shaped width at finger_speed, and to build up the grip.
        self._hold(0.5 * command.width / cfg.finger_speed + 0.06)
        _, _, between = self._gripper_contacts()
        self._enter("lift")
        lifted_to = stopped + np.array([0.0, 0.0, cfg.lift_height])
        self._move(stopped, lifted_to, quat, 0.5)
        self._hold(cfg.hold_time)
        # Fingers that lost their object are still closing at finger_speed: let them come to rest,
        # so that the final width says what they hold (0 for nothing), not how far they had got.
        step = 0.02  # [s]; at most the time to close the full stroke
        for _ in range(int(0.5 * cfg.gripper.max_stroke / cfg.finger_speed / step) + 1):
            if max(abs(self.data.qvel[d]) for d in self._finger_dof) < 0.002:  # [m/s]: at rest
                break
            self._hold(step)
        return between

    def _lifted_object(self) -> int | None:
        """Step 4: the index of a pick-bin object held between the fingers, lifted above half the lift height."""
        _, _, holding = self._gripper_contacts()
        floor = self.config.T_world_bin[2, 3]
        for i in sorted(holding):
            if self.state.in_pick_bin[i] and self.object_position(i)[2] > floor + 0.5 * self.config.lift_height:
                return i
        return None

    def _pick_bin_heights(self) -> dict[int, float]:
        """Object index -> height [m] (world z) of every object in the pick bin."""
        return {i: float(self.object_position(i)[2]) for i, inside in enumerate(self.state.in_pick_bin) if inside}

    def _raised_since(self, heights: dict[int, float]) -> list[int]:
        """The objects of ``heights`` that are now more than half the lift height higher: carried."""
        rise = 0.5 * self.config.lift_height
        return [i for i, z in heights.items() if self.object_position(i)[2] - z > rise]

    def _release(self, carried: list[int], problem: str | None) -> str | None:
        """The objects carried go to the filing bin, the hand home; the bin settles.  Returns the
        physics problem of the attempt (``problem``, the one seen before, or one seen now), or None."""
        for index in carried:
            self.state.in_pick_bin[index] = False
            self._to_filing_bin(index)
        if self.carrier is not None:
            self.carrier.travel_to_place(self)
        self._park_hand()
        self._settle(max_steps=int(0.6 / self.config.timestep), min_steps=5)
        problem = problem or self._unstable()
        if problem is None:
            self._remove_escaped()
        return problem
