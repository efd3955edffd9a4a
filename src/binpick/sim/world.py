"""The simulated bin-picking cell: scenes from seeds, observation, and the grasp primitive.

:class:`SimCell` implements :class:`binpick.cell.Cell`.  ``reset(seed)`` builds a new scene: the
chosen number of objects from an object set are dropped into the pick bin and settled.
``execute(command)`` runs the paper's primitive (Sec. III-B, steps 4-6) in physics:

1. put the hand at a pre-grasp pose on the approach axis, above everything in the bin, with the
   fingers pre-shaped to the command's width;
2. approach linearly along the grasp's -z until the commanded pose, or until the contact force on
   the gripper exceeds ``contact_force_stop`` (the force sensor); then retract ``retract``;
3. close with force-limited fingers, lift by ``lift_height`` and hold for ``hold_time`` (standing in
   for the move to the filing bin);
4. success (reward 1) if the fingers stay apart by more than ``min_hold_width`` with an object
   lifted between them; that object is released into the filing bin.

Unstable physics (NaN state, an object flung out of the cell, interpenetration deeper than 2 cm) is
detected after every phase; such an attempt is reported with ``unstable=True`` (never as a grasp
result) and the scene is rebuilt from its seed.  The same seed and the same commands give the same
outcomes: MuJoCo is deterministic and every random draw comes from generators seeded from the seed.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import time
from dataclasses import dataclass

import mujoco
import numpy as np

from ..cell import GraspCommand, GraspOutcome
from ..errors import ConfigError
from ..frame import RGBDFrame
from ..geometry import make_transform, matrix_from_quaternion, quaternion_from_matrix
from .camera import SimCamera
from .objects import ObjectSet, ObjectSpec, object_set
from .scene import OBJECT_PREFIX, SimConfig, build_mjcf

__all__ = ["SimCell", "SceneState", "Snapshot"]

_SETTLE_SPEED = 0.02  # [m/s] objects slower than this (and ...
_SETTLE_SPIN = 2.0  # [rad/s] ... turning slower than this) count as at rest
_MAX_PENETRATION = 0.02  # [m]
_CELL_RADIUS = 1.0  # [m] objects farther from the pick bin than this have left the cell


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


@dataclass
class SceneState:
    """Book-keeping of one episode's scene."""

    seed: int
    objects: list[ObjectSpec]
    in_pick_bin: list[bool]
    lost: int = 0
    """Objects that fell out of the pick bin (counted, not hidden)."""
    settle_steps: int = 0


@dataclass(frozen=True)
class Snapshot:
    """Everything :meth:`SimCell.restore` needs to put a scene back exactly as it was."""

    physics: np.ndarray
    """MuJoCo's integration state (``mjSTATE_INTEGRATION``: time, positions, velocities, controls, warm start)."""
    gravity_compensation: np.ndarray
    """(bodies,) ``model.body_gravcomp``: objects parked in the filing bin float."""
    scene: SceneState
    noise_rng: dict
    """The camera noise generator's state, so that the next observation repeats too."""
    observations: int


class SimCell:
    """The MuJoCo cell (see the module docstring).

    Parameters
    ----------
    config
        The cell (bin, gripper, camera, physics).
    objects
        Object set name or folder (see :func:`binpick.sim.objects.object_set`), or an ObjectSet.
    count
        Objects per scene.
    seed
        Seed of the first scene; later resets without a seed continue from it deterministically.
    """

    def __init__(
        self, config: SimConfig | None = None, objects: str | ObjectSet = "train", count: int = 20, seed: int = 0
    ):
        self.config = config or SimConfig()
        self.object_set = objects if isinstance(objects, ObjectSet) else object_set(objects)
        if count < 0:
            raise ConfigError("count must not be negative")
        self.count = count
        self.bin = self.config.placed_bin()
        self.model: mujoco.MjModel | None = None
        self.data: mujoco.MjData | None = None
        self.camera: SimCamera | None = None
        self.state: SceneState | None = None
        self._next_seed = seed
        self._observations = 0
        self._video: list[np.ndarray] | None = None
        self.reset(seed)

    # ------------------------------------------------------------------ scene

    def reset(self, seed: int | None = None, count: int | None = None) -> int:
        """Build and settle a new scene; returns the number of objects in the pick bin."""
        seed = self._next_seed if seed is None else int(seed)
        self._next_seed = seed + 1
        count = self.count if count is None else count
        rng = np.random.default_rng([seed, 17])
        specs = self._scaled(self.object_set.sample(rng, count) if count else [])
        poses = self._drop_poses(specs, rng)
        if self.camera is not None:
            self.camera.close()
        self.model = mujoco.MjModel.from_xml_string(build_mjcf(self.config, specs, poses))
        self.data = mujoco.MjData(self.model)
        self._index_model()
        self._park_hand()
        mujoco.mj_forward(self.model, self.data)
        self.camera = SimCamera(self.model, self.config)
        self.state = SceneState(seed, specs, [True] * len(specs))
        self._noise_rng = np.random.default_rng([seed, 23])
        self.state.settle_steps = self._settle(max_steps=int(3.0 / self.config.timestep))
        self._remove_escaped()
        self._observations = 0
        return self.remaining()

    def _scaled(self, specs: list[ObjectSpec]) -> list[ObjectSpec]:
        """The objects with the cell's friction and density scales applied (a randomized cell)."""
        friction, density = self.config.object_friction_scale, self.config.object_density_scale
        if friction == 1.0 and density == 1.0:
            return specs
        return [dataclasses.replace(s, friction=s.friction * friction, density=s.density * density) for s in specs]

    def snapshot(self) -> Snapshot:
        """The scene as it is now, for :meth:`restore`: to try several grasps on one and the same
        scene (paired comparisons of planners, ``binpick compare``)."""
        # After mj_step the derived quantities (body poses, which the camera renders) lag the state
        # by a step; restore() recomputes them, so do it here too, or the two observations differ.
        mujoco.mj_forward(self.model, self.data)
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        physics = np.empty(mujoco.mj_stateSize(self.model, spec))
        mujoco.mj_getState(self.model, self.data, physics, spec)
        return Snapshot(
            physics,
            self.model.body_gravcomp.copy(),
            copy.deepcopy(self.state),
            copy.deepcopy(self._noise_rng.bit_generator.state),
            self._observations,
        )

    def restore(self, snapshot: Snapshot) -> None:
        """Put the scene back as :meth:`snapshot` saw it (also after an unstable attempt rebuilt it):
        the same commands then give the same outcomes."""
        if snapshot.scene.objects != self.state.objects:
            raise ValueError("the snapshot is of another scene")
        mujoco.mj_setState(self.model, self.data, snapshot.physics, mujoco.mjtState.mjSTATE_INTEGRATION)
        self.model.body_gravcomp[:] = snapshot.gravity_compensation
        self.state = copy.deepcopy(snapshot.scene)
        self._noise_rng.bit_generator.state = copy.deepcopy(snapshot.noise_rng)
        self._observations = snapshot.observations
        mujoco.mj_forward(self.model, self.data)

    def _drop_poses(self, specs: list[ObjectSpec], rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray]]:
        """Random positions in layers above the bin, far enough apart not to start interpenetrating."""
        centre = self.config.T_world_bin[:3, 3]
        half = self.bin.half_extents
        poses, placed = [], []
        height = 0.02
        for spec in specs:
            radius = spec.radius
            limit = np.maximum(half - radius, 0.005)
            for _ in range(50):
                xy = rng.uniform(-limit, limit)
                if all(np.linalg.norm(xy - p[:2]) > radius + r or abs(height - p[2]) > radius + r for p, r in placed):
                    break
            else:
                height += 2 * radius + 0.01
                xy = rng.uniform(-limit, limit)
            position = np.array([xy[0], xy[1], height + radius]) + centre
            if any(np.linalg.norm(position - (p + centre)) < radius + r for p, r in placed):
                height += 2 * radius + 0.01
                position[2] = centre[2] + height + radius
            placed.append((position - centre, radius))
            quaternion = rng.normal(size=4)
            poses.append((position, quaternion / np.linalg.norm(quaternion)))
        return poses

    def _index_model(self) -> None:
        m = self.model
        name = lambda kind, i: mujoco.mj_id2name(m, kind, i) or ""  # noqa: E731
        self._hand_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "hand")
        self._target_mocap = m.body_mocapid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "target")]
        self._hand_qpos = m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "hand_free")]
        self._hand_dof = m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "hand_free")]
        self._finger_qpos = [
            m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f)] for f in ("finger_left", "finger_right")
        ]
        self._finger_dof = [
            m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f)] for f in ("finger_left", "finger_right")
        ]
        self._finger_act = [
            mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f) for f in ("finger_left", "finger_right")
        ]
        self._finger_geoms = {
            mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f) for f in ("finger_left", "finger_right")
        }
        self._palm_geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "palm")
        self._gripper_geoms = self._finger_geoms | {self._palm_geom}
        self._object_bodies = [i for i in range(m.nbody) if name(mujoco.mjtObj.mjOBJ_BODY, i).startswith(OBJECT_PREFIX)]
        self._object_qpos = [m.jnt_qposadr[m.body_jntadr[b]] for b in self._object_bodies]
        self._object_dof = [m.jnt_dofadr[m.body_jntadr[b]] for b in self._object_bodies]
        # What each geom is, for reporting collisions.
        self._geom_kind = {}
        for g in range(m.ngeom):
            geom_name = name(mujoco.mjtObj.mjOBJ_GEOM, g)
            body = m.geom_bodyid[g]
            if body in self._object_bodies:
                self._geom_kind[g] = "object"
            elif geom_name.startswith(("bin_wall", "filing_wall")):
                self._geom_kind[g] = "wall"
            elif geom_name.startswith(("bin_floor", "filing_floor")):
                self._geom_kind[g] = "floor"
            elif geom_name == "table":
                self._geom_kind[g] = "table"

    def _set_hand(self, T_world_grasp: np.ndarray) -> None:
        """Teleport hand and mocap target to a grasp-frame pose, at rest."""
        position = T_world_grasp[:3, 3]
        quaternion = quaternion_from_matrix(T_world_grasp[:3, :3])
        self.data.qpos[self._hand_qpos : self._hand_qpos + 3] = position
        self.data.qpos[self._hand_qpos + 3 : self._hand_qpos + 7] = quaternion
        self.data.qvel[self._hand_dof : self._hand_dof + 6] = 0.0
        self.data.mocap_pos[self._target_mocap] = position
        self.data.mocap_quat[self._target_mocap] = quaternion

    def _park_hand(self) -> None:
        self._set_hand(make_transform(np.eye(3), [0.0, -0.6, 0.6]))
        self._set_fingers(self.config.gripper.max_stroke, teleport=True)

    def _set_fingers(self, opening: float, teleport: bool = False) -> None:
        half = 0.5 * min(max(opening, 0.0), self.config.gripper.max_stroke)
        for act, qpos, dof in zip(self._finger_act, self._finger_qpos, self._finger_dof):
            self.data.ctrl[act] = half
            if teleport:
                self.data.qpos[qpos] = half
                self.data.qvel[dof] = 0.0

    def opening(self) -> float:
        """Current opening between the jaws [m]."""
        return float(self.data.qpos[self._finger_qpos[0]] + self.data.qpos[self._finger_qpos[1]])

    def _at_rest(self) -> bool:
        """All objects in the pick bin slower than _SETTLE_SPEED and turning slower than _SETTLE_SPIN."""
        for dof, inside in zip(self._object_dof, self.state.in_pick_bin):
            if inside:
                velocity = self.data.qvel[dof : dof + 6]
                if np.abs(velocity[:3]).max() > _SETTLE_SPEED or np.abs(velocity[3:]).max() > _SETTLE_SPIN:
                    return False
        return True

    def _step(self) -> None:
        mujoco.mj_step(self.model, self.data)
        if self._video is not None:
            self._steps += 1
            if self._steps % self._video_every == 0:
                self._video.append(self.camera.render_rgb(self.data))

    def record(self, every_steps: int = 10) -> list[np.ndarray]:
        """Start collecting an RGB frame every ``every_steps`` physics steps; returns the list it fills.

        ``stop_recording()`` ends it.  For looking at a grasp (``binpick sim --video``), not for learning.
        """
        self._video, self._video_every, self._steps = [], max(1, every_steps), 0
        return self._video

    def stop_recording(self) -> None:
        self._video = None

    def _settle(self, max_steps: int, min_steps: int = 10) -> int:
        """Step until the objects in the pick bin are at rest (or ``max_steps``); returns steps taken."""
        calm = 0
        for step in range(max_steps):
            self._step()
            calm = calm + 1 if self._at_rest() else 0
            if step >= min_steps and calm >= 5:
                return step + 1
        return max_steps

    def object_position(self, index: int) -> np.ndarray:
        q = self._object_qpos[index]
        return self.data.qpos[q : q + 3].copy()

    def _inside_pick_bin(self, index: int) -> bool:
        position = self.object_position(index)
        floor = self.config.T_world_bin[2, 3]
        return bool(self.bin.contains(position[None])[0] and floor - 0.02 < position[2] < floor + 0.5)

    def _remove_escaped(self) -> None:
        """Objects that are no longer in the pick bin leave the episode (and are counted)."""
        for i in range(len(self._object_bodies)):
            if self.state.in_pick_bin[i] and not self._inside_pick_bin(i):
                self.state.in_pick_bin[i] = False
                self.state.lost += 1
                self._to_filing_bin(i)

    def _to_filing_bin(self, index: int) -> None:
        centre = self.config.T_world_bin[:3, 3] + np.array([*self.config.filing_offset, 0.0])
        q, d = self._object_qpos[index], self._object_dof[index]
        # Stacked high above the filing bin's centre, well apart, so released objects never meet.
        self.data.qpos[q : q + 3] = centre + np.array([0.0, 0.0, 2.0 + 0.2 * index])
        self.data.qpos[q + 3 : q + 7] = (1.0, 0.0, 0.0, 0.0)
        self.data.qvel[d : d + 6] = 0.0
        body = self._object_bodies[index]
        self.model.body_gravcomp[body] = 1.0  # parked: it floats, costs no contacts, never falls back
        # Positions for rendering and contacts are computed from qpos by the next forward pass; without
        # one here, the next frame (after _remove_escaped, the last step of a grasp) still showed the
        # object where it was.
        mujoco.mj_forward(self.model, self.data)

    def place_object(self, index: int, position_world, quaternion=(1.0, 0.0, 0.0, 0.0), settle: bool = True) -> None:
        """Put object ``index`` at a pose (position [m], quaternion w, x, y, z) and let the bin settle.

        For scripted scenarios and tests (a box against a wall, say); learning never uses it.
        """
        q, d = self._object_qpos[index], self._object_dof[index]
        self.data.qpos[q : q + 3] = position_world
        self.data.qpos[q + 3 : q + 7] = np.asarray(quaternion, dtype=float) / np.linalg.norm(quaternion)
        self.data.qvel[d : d + 6] = 0.0
        self.model.body_gravcomp[self._object_bodies[index]] = 0.0
        self.state.in_pick_bin[index] = True
        mujoco.mj_forward(self.model, self.data)
        if settle:
            self._settle(max_steps=int(1.5 / self.config.timestep))

    @property
    def gripper(self):
        """The cell's gripper (:class:`binpick.gripper.Gripper`), as a learning loop plans with it."""
        return self.config.gripper

    def close(self) -> None:
        """Release the renderer (the cell is not used again)."""
        if self.camera is not None:
            self.camera.close()
            self.camera = None

    def remaining(self) -> int:
        """Objects still in the pick bin."""
        return int(sum(self.state.in_pick_bin))

    # ------------------------------------------------------------------ observation

    def observe(self) -> RGBDFrame:
        """An RGBD frame of the pick bin (noisy if the config's noise model is enabled)."""
        self._observations += 1
        return self.camera.render(self.data, self._noise_rng if self.config.noise.enabled else None)

    # ------------------------------------------------------------------ the primitive

    def _unstable(self) -> str | None:
        if not (np.all(np.isfinite(self.data.qpos)) and np.all(np.isfinite(self.data.qvel))):
            return "non-finite state"
        centre = self.config.T_world_bin[:3, 3]
        for i, inside in enumerate(self.state.in_pick_bin):
            if inside and np.linalg.norm(self.object_position(i) - centre) > _CELL_RADIUS:
                return f"object {i} left the cell"
        if self.data.ncon and self.data.contact.dist[: self.data.ncon].min() < -_MAX_PENETRATION:
            return "interpenetration"
        return None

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

    def execute(self, command: GraspCommand) -> GraspOutcome:
        """Run the grasp primitive (see the module docstring): approach, close and lift, judge, release."""
        started = time.perf_counter()
        approach = self._approach(command)
        problem = approach.problem
        between = self._close_and_lift(command, approach.stopped)
        problem = problem or self._unstable()
        width = self.opening()
        taken = self._lifted_object()
        reward = int(problem is None and taken is not None and width > self.config.min_hold_width)
        problem = self._release(taken if reward else None, problem)
        outcome = GraspOutcome(
            reward=reward if problem is None else 0,
            final_width=width,
            object_id=self.state.objects[taken].name if (reward and taken is not None) else None,
            collisions=tuple(sorted(approach.touched)),
            stop_height=approach.stop_height,
            unstable=problem is not None,
            duration=time.perf_counter() - started,
            details={
                "touched_before_lift": sorted(int(i) for i in between),
                "problem": problem,
                "orientation_error": approach.orientation_error,
                "T_world_hand_at_contact": approach.hand_pose.tolist(),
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
        pregrasp = goal + self._pregrasp_distance(command) * up
        self._set_hand(make_transform(T[:3, :3], pregrasp))
        self._set_fingers(command.width, teleport=True)
        mujoco.mj_forward(self.model, self.data)
        problem = self._unstable()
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
        self._set_fingers(0.0)
        # Long enough to close the pre-shaped width at finger_speed, and to build up the grip.
        self._hold(0.5 * command.width / cfg.finger_speed + 0.06)
        _, _, between = self._gripper_contacts()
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

    def _release(self, taken: int | None, problem: str | None) -> str | None:
        """The object taken (if any) goes to the filing bin, the hand home; the bin settles.  Returns
        the physics problem of the attempt (``problem``, the one seen before, or one seen now), or None."""
        if taken is not None:
            self.state.in_pick_bin[taken] = False
            self._to_filing_bin(taken)
        self._park_hand()
        self._settle(max_steps=int(0.6 / self.config.timestep), min_steps=5)
        problem = problem or self._unstable()
        if problem is None:
            self._remove_escaped()
        return problem

    def hand_pose(self) -> np.ndarray:
        """(4, 4) current pose of the hand's grasp frame in the world."""
        q = self._hand_qpos
        return make_transform(matrix_from_quaternion(self.data.qpos[q + 3 : q + 7]), self.data.qpos[q : q + 3])
