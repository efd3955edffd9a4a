"""A real arm executing the grasps in the simulator's physics: the FR3's links move with the hand.

:class:`ArmCarrier` is a carrier of :class:`binpick.sim.world.SimCell`
(:meth:`~binpick.sim.world.SimCell.attach_carrier`).  It adds the arm's links 0-7 to the scene as
kinematic (mocap) bodies with their collision meshes (franky-sim's FR3, :mod:`binpick.drivers.reach`),
placed by the robot's base pose ``T_base_world``; they push the objects they meet.  For each grasp:

- ``refuse``: the IK from the arm's posture through the primitive's own poses (its pre-grasp above
  everything, the grasp, the lift), as :meth:`~binpick.drivers.reach.ArmReach.follow` checks them; a
  grasp it cannot follow is not executed (a failure, ``details["refused"]``).
- ``to_pre_grasp``: a joint motion (:class:`~binpick.drivers.cycle.JointMotion`, at the arm's joint
  limits) from where the arm is to the pre-grasp posture, stepped in the physics with the hand held
  on the flange.
- ``approach``, ``close``, ``lift``: the primitive's steps as before (the lift with its hold);
  every few physics steps the IK follows the hand's actual pose and the links are moved there.
- ``to_place``: a joint motion to the place posture (carried objects are put into the filing bin as
  without an arm: their transport is not simulated).

What it counts per grasp (``details["arm"]``): simulated seconds per phase, each contact of a
link (or, while the arm moves the hand between grasps, of the hand) with an object, a wall or the
floor, and the steps where the IK could not follow the hand.  Links against the bin's walls and
floor are checked on the reach model's boxes (MuJoCo does not collide two kinematic bodies).
"""

from __future__ import annotations

import math

import numpy as np

from ..geometry import invert_transform, quaternion_from_matrix
from .arm_policy import place_posture
from .cycle import ArmLimits, JointMotion
from .reach import ArmReach

__all__ = ["ArmCarrier", "LINK_PREFIX", "physics_summary"]

LINK_PREFIX = "arm_link"
"""Names of the arm's bodies in the cell's scene: ``arm_link0`` ... ``arm_link7``."""

_FOLLOW_EVERY = 5
"""Physics steps between two IK updates while the primitive moves the hand (2 mm at 0.4 m/s)."""
_PRIMITIVE_STEPS = ("approach", "close", "lift")
"""The primitive's steps, in which the arm follows the hand (:meth:`ArmCarrier.enter`)."""


class ArmCarrier:
    """The arm of ``reach`` at ``T_base_world`` (4, 4), moving under ``limits``; it drops each object
    at ``place`` (nq,) [rad] (default: :func:`~binpick.drivers.arm_policy.place_posture`) and waits
    there while a scene is built: objects dropped into the bin would fall onto links over it."""

    def __init__(self, reach: ArmReach, T_base_world: np.ndarray, limits: ArmLimits, place: np.ndarray | None = None):
        self.reach, self.limits = reach, limits
        self.T_world_base = invert_transform(np.asarray(T_base_world, dtype=float))
        self.place = place_posture(reach) if place is None else np.asarray(place, dtype=float)
        self.posture = self.place.copy()
        self.reports: list[dict] = []
        """One report per grasp executed or refused (see :meth:`report`)."""
        self._phase: str | None = None
        self._steps_since_follow = 0
        self._new_report()

    # ------------------------------------------------------------------ the scene

    def extend(self, spec) -> None:
        """Add the links (mocap bodies, collision meshes in group 3: no camera sees them) to ``spec``."""
        for k, path in self.reach.link_meshes():
            spec.add_mesh(name=f"{LINK_PREFIX}{k}_mesh", file=path)
            body = spec.worldbody.add_body(name=f"{LINK_PREFIX}{k}", mocap=True)
            body.add_geom(
                name=f"{LINK_PREFIX}{k}", type=self.reach.mujoco.mjtGeom.mjGEOM_MESH,
                meshname=f"{LINK_PREFIX}{k}_mesh", group=3, rgba=[0.9, 0.9, 0.9, 1.0],
            )  # fmt: skip
            for hand_part in ("hand", "finger_left", "finger_right"):  # the hand sits on the flange
                spec.add_exclude(bodyname1=f"{LINK_PREFIX}{k}", bodyname2=hand_part)

    def attach(self, cell) -> None:
        """Index the links of the cell's freshly built model and put them where the arm is."""
        model, mujoco = cell.model, self.reach.mujoco
        self._mocap = []
        self._link_geoms = {}
        for k in range(8):
            body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"{LINK_PREFIX}{k}")
            self._mocap.append(model.body_mocapid[body])
            self._link_geoms[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"{LINK_PREFIX}{k}")] = k
        self._place_links(cell, self.posture)
        mujoco.mj_forward(model, cell.data)

    def _place_links(self, cell, q: np.ndarray) -> np.ndarray:
        """Put the links at joint positions ``q``; returns the grasp frame's world pose (4, 4) there."""
        links, T_base_grasp = self.reach.kinematics(q)
        for mocap, T_base_link in zip(self._mocap, links):
            T_world_link = self.T_world_base @ T_base_link
            cell.data.mocap_pos[mocap] = T_world_link[:3, 3]
            cell.data.mocap_quat[mocap] = quaternion_from_matrix(T_world_link[:3, :3])
        return self.T_world_base @ T_base_grasp

    # ------------------------------------------------------------------ a grasp

    def refuse(self, cell, command) -> str | None:
        """Why the arm cannot follow the primitive's poses for ``command`` from its posture, or None."""
        self._new_report()
        grasp = command.T_world_grasp
        lift = grasp.copy()
        lift[2, 3] += cell.config.lift_height
        poses = [invert_transform(self.T_world_base) @ T for T in (cell._pregrasp_pose(command), grasp, lift)]
        problem, postures = self.reach.follow(poses, self.posture)
        if problem is not None:
            self._report["refused"] = problem
            self.reports.append(self._report)
            return problem
        self._pre_grasp = postures[0][1]
        return None

    def travel(self, cell, T_world_grasp: np.ndarray) -> None:
        """The joint motion to the pre-grasp posture, in the physics; then the primitive moves the
        hand and the links follow it (:meth:`enter`).  ``T_world_grasp`` (4, 4): the pre-grasp pose
        the primitive asks for, whose posture :meth:`refuse` found."""
        self._move(cell, JointMotion.between(self.posture, self._pre_grasp, self.limits), "to_pre_grasp")
        self._phase, self._steps_since_follow = None, 0

    def enter(self, step: str) -> None:
        """The primitive's ``step`` (one of approach, close, lift) begins: its steps are timed as it."""
        self._phase = step

    def travel_to_place(self, cell) -> None:
        """The joint motion from where the lift ended to the place posture, in the physics."""
        self._follow(cell)
        self._move(cell, JointMotion.between(self.posture, self.place, self.limits), "to_place")
        self._phase = None
        self.reports.append(self._report)

    def report(self) -> dict:
        """This grasp's record: ``phases_s`` {phase: simulated seconds} (to_pre_grasp, approach,
        close, lift, to_place), ``contacts`` [what touched what, in which phase], ``lost_track``
        (IK updates that failed) and ``refused`` (the reason, or None)."""
        return self._report

    def _new_report(self) -> None:
        self._report = {"phases_s": {}, "contacts": [], "lost_track": 0, "refused": None}

    # ------------------------------------------------------------------ stepping

    def on_step(self, cell) -> None:
        """Before each physics step: count the step's time, and in the grasp phase let the arm follow."""
        if self._phase is None:
            return
        phases = self._report["phases_s"]
        phases[self._phase] = phases.get(self._phase, 0.0) + cell.config.timestep
        if self._phase in _PRIMITIVE_STEPS:
            self._steps_since_follow += 1
            if self._steps_since_follow >= _FOLLOW_EVERY:
                self._steps_since_follow = 0
                self._follow(cell)
                self._record_bin_contact()
            self._record_contacts(cell, hand=False)

    def _follow(self, cell) -> None:
        """Move the links to the IK posture of the hand's actual pose (from the last posture)."""
        T_base_grasp = invert_transform(self.T_world_base) @ cell.hand_pose()
        q = self.reach.solve(self.posture, T_base_grasp)
        if q is None:
            self._report["lost_track"] += 1
            return
        self.posture = q
        self._place_links(cell, q)

    def _move(self, cell, motion: JointMotion, phase: str) -> None:
        """Step a joint motion in the physics, the hand held on the flange (teleported with it)."""
        self._phase = phase
        steps = max(1, math.ceil(motion.duration / cell.config.timestep))
        for step in range(1, steps + 1):
            q = motion.at(step * motion.duration / steps)
            cell._set_hand(self._place_links(cell, q))
            cell._step()
            self._record_contacts(cell, hand=True)
            if step % _FOLLOW_EVERY == 0 or step == steps:
                self.posture = q
                self._record_bin_contact()
        self.posture = motion.end.copy()

    def _record_contacts(self, cell, hand: bool) -> None:
        """Note the links (and with ``hand`` the hand) touching objects, walls or the floor in the
        last step (MuJoCo collides kinematic links with the objects only)."""
        seen = set()
        for contact in cell.data.contact[: cell.data.ncon]:
            if contact.dist >= 0:
                continue
            for mine, other in ((contact.geom1, contact.geom2), (contact.geom2, contact.geom1)):
                kind = cell._geom_kind.get(other)
                if kind is None:
                    continue
                if mine in self._link_geoms:
                    seen.add(f"link{self._link_geoms[mine]} touches the {kind} ({self._phase})")
                elif hand and mine in cell._gripper_geoms:
                    seen.add(f"hand touches the {kind} ({self._phase})")
        if not seen.issubset(self._report["contacts"]):  # sorted again only when something is new
            self._report["contacts"] = sorted(seen.union(self._report["contacts"]))

    def _record_bin_contact(self) -> None:
        """Note a link inside the reach model's bin walls, floor or camera box at the arm's posture."""
        touching = self.reach.link_touching_bin(self.posture)
        if touching and f"{touching} ({self._phase})" not in self._report["contacts"]:
            self._report["contacts"] = sorted([*self._report["contacts"], f"{touching} ({self._phase})"])


def physics_summary(carriers: list[ArmCarrier], successes: int, plan_s: float) -> dict:
    """Over the grasps of ``carriers``: how many were executed and refused, how many executed ones
    had an arm contact (each contact's count), simulated seconds per phase (total and median), and
    picks per hour in simulated time with ``plan_s`` [s] of planning in series (the hand's opening
    at the place is not simulated: objects are put into the filing bin)."""
    reports = [report for carrier in carriers for report in carrier.reports]
    executed = [report for report in reports if report["refused"] is None]
    contacts: dict[str, int] = {}
    for report in executed:
        for contact in report["contacts"]:
            contacts[contact] = contacts.get(contact, 0) + 1
    names = sorted({name for report in executed for name in report["phases_s"]})
    arm_s = sum(sum(report["phases_s"].values()) for report in executed)
    return {
        "executed": len(executed),
        "refused": len(reports) - len(executed),
        "refusals": sorted({report["refused"].split(":")[0] for report in reports if report["refused"]}),
        "executed_with_contact": sum(bool(report["contacts"]) for report in executed),
        "contacts": dict(sorted(contacts.items())),
        "lost_track": sum(report["lost_track"] for report in executed),
        "arm_s": arm_s,
        "median_phase_s": {n: float(np.median([r["phases_s"].get(n, 0.0) for r in executed])) for n in names},
        "picks_per_hour": 3600 * successes / (arm_s + plan_s) if arm_s + plan_s else float("nan"),
    }
