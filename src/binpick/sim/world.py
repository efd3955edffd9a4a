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
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from ..errors import ConfigError
from ..frame import RGBDFrame
from ..geometry import make_transform, matrix_from_quaternion, quaternion_from_matrix
from .camera import SimCamera
from .dropping import drop_poses, fitting
from .objects import ObjectSet, ObjectSpec, object_set
from .primitive import GraspPrimitive
from .scene import OBJECT_PREFIX, SimConfig, build_mjcf

if TYPE_CHECKING:
    from ..workspace import Bin

__all__ = ["SimCell", "SceneState", "Snapshot"]

_SETTLE_SPEED = 0.02  # [m/s] objects slower than this (and ...
_SETTLE_SPIN = 2.0  # [rad/s] ... turning slower than this) count as at rest
_MAX_PENETRATION = 0.02  # [m]
_CELL_RADIUS = 1.0  # [m] objects farther from the pick bin than this have left the cell


@dataclass
class SceneState:
    """Book-keeping of one episode's scene."""

    seed: int
    objects: list[ObjectSpec]
    in_pick_bin: list[bool]
    lost: int = 0
    """Objects that fell out of the pick bin (counted, not hidden), while dropping and since."""
    settle_steps: int = 0
    lost_dropping: int = 0
    """Of ``lost``, those that fell out while the scene was dropped and settled."""
    not_dropped: int = 0
    """Objects asked for but not dropped: they would not fit the bin (:func:`binpick.sim.dropping.fitting`)."""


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


class SimCell(GraspPrimitive):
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
        self.planning_bin: Bin | None = None
        """What a learning run plans on instead of ``bin`` (None: ``bin``), as the cell source sets it."""
        self.model: mujoco.MjModel | None = None
        self.data: mujoco.MjData | None = None
        self.camera: SimCamera | None = None
        self.state: SceneState | None = None
        self._next_seed = seed
        self._observations = 0
        self._video: list[np.ndarray] | None = None
        self.carrier = None
        """What carries the hand between grasps (an arm: :meth:`attach_carrier`), or None: it is teleported."""
        self.reset(seed)

    # ------------------------------------------------------------------ scene

    def reset(self, seed: int | None = None, count: int | None = None) -> int:
        """Build and settle a new scene; returns the number of objects in the pick bin."""
        seed = self._next_seed if seed is None else int(seed)
        self._next_seed = seed + 1
        count = self.count if count is None else count
        rng = np.random.default_rng([seed, 17])
        drawn = self._scaled(self.object_set.sample(rng, count) if count else [])
        specs = fitting(drawn, self.bin)
        poses = drop_poses(specs, self.bin, rng)
        if self.camera is not None:
            self.camera.close()
        self.model = self._compile(build_mjcf(self.config, specs, poses))
        self.data = mujoco.MjData(self.model)
        self._index_model()
        if self.carrier is not None:
            self.carrier.attach(self)
        self._park_hand()
        mujoco.mj_forward(self.model, self.data)
        self.camera = SimCamera(self.model, self.config)
        self.state = SceneState(seed, specs, [True] * len(specs), not_dropped=len(drawn) - len(specs))
        self._noise_rng = np.random.default_rng([seed, 23])
        self.state.settle_steps = self._settle(max_steps=int(3.0 / self.config.timestep))
        self._part_interlocked()
        self._drop_escaped_again(np.random.default_rng([seed, 29]))
        self._remove_escaped()
        self.state.lost_dropping = self.state.lost
        self._observations = 0
        return self.remaining()

    def _part_interlocked(self, tries: int = 3) -> None:
        """Objects that settled into each other deeper than the physics can resolve (thin convex
        parts of scanned objects can interlock) are taken out again, the later one of the deepest
        pair each time, and counted as not dropped; the bin settles again."""
        for _ in range(tries):
            pair = self._deepest_object_pair()
            if pair is None:
                return
            later = max(pair)
            self.state.in_pick_bin[later] = False
            self.state.not_dropped += 1
            self._to_filing_bin(later)
            self._settle(max_steps=int(1.0 / self.config.timestep))

    def _drop_escaped_again(self, rng: np.random.Generator) -> None:
        """Objects that bounced or rolled out of the bin while the scene was dropped are dropped once
        more, from just above the pile near the bin's centre (a person filling a bin puts back what
        fell out); those that leave it again are lost while dropping."""
        escaped = [i for i, inside in enumerate(self.state.in_pick_bin) if inside and not self._inside_pick_bin(i)]
        if not escaped:
            return
        centre, half = self.config.T_world_bin[:3, 3], 0.25 * self.bin.half_extents
        kept = [i for i, inside in enumerate(self.state.in_pick_bin) if inside and i not in escaped]
        top = max([self.object_position(i)[2] + self.state.objects[i].radius for i in kept], default=centre[2])
        for index in escaped:
            radius = self.state.objects[index].radius
            position = centre + np.array([*rng.uniform(-half, half), 0.0])
            position[2] = top + radius + 0.01
            self.place_object(index, position, rng.normal(size=4), settle=False)
            top += 2 * radius + 0.01
        self._settle(max_steps=int(2.0 / self.config.timestep))

    def _deepest_object_pair(self) -> tuple[int, int] | None:
        """The indices of the two objects whose contact is deeper than ``_MAX_PENETRATION``, deepest first."""
        contacts = [k for k in range(self.data.ncon) if self.data.contact.dist[k] < -_MAX_PENETRATION]
        body = {b: i for i, b in enumerate(self._object_bodies)}
        for k in sorted(contacts, key=lambda k: self.data.contact.dist[k]):
            geoms = self.data.contact[k].geom1, self.data.contact[k].geom2
            objects = [body.get(int(self.model.geom_bodyid[g])) for g in geoms]
            if None not in objects:
                return objects[0], objects[1]
        return None

    def _scaled(self, specs: list[ObjectSpec]) -> list[ObjectSpec]:
        """The objects with the cell's friction, density and size scales applied (a randomized cell)."""
        friction, density = self.config.object_friction_scale, self.config.object_density_scale
        size = self.config.object_size_scale
        if friction == 1.0 and density == 1.0 and size == 1.0:
            return specs
        return [
            dataclasses.replace(s, friction=s.friction * friction, density=s.density * density).resized(size)
            for s in specs
        ]

    def attach_carrier(self, carrier) -> None:
        """Let ``carrier`` move the hand between grasps and share the physics (an arm's links:
        :class:`binpick.drivers.arm_physics.ArmCarrier`); the scene is built again with its bodies.

        A carrier has ``extend(spec)`` (adds its bodies to the scene's ``mujoco.MjSpec``),
        ``attach(cell)`` (after each build), ``on_step(cell)`` (before each physics step),
        ``refuse(cell, command)`` (a reason not to execute, or None), ``travel(cell, T_world_grasp)``
        (to the pre-grasp pose), ``enter(step)`` (the primitive's ``approach``, ``close``, ``lift``),
        ``travel_to_place(cell)`` (after the lift) and ``report()`` (a dict, the outcome's
        ``details["arm"]``).
        """
        self.carrier = carrier
        self.reset(self.state.seed)

    def _compile(self, xml: str) -> mujoco.MjModel:
        if self.carrier is None:
            return mujoco.MjModel.from_xml_string(xml)
        spec = mujoco.MjSpec.from_string(xml)
        self.carrier.extend(spec)
        return spec.compile()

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
        if self.carrier is not None:
            self.carrier.on_step(self)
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

        For scripted scenarios and tests (a box against a wall, say), and for objects that fell out
        while the scene was dropped (:meth:`reset` puts them back once).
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

    def hand_pose(self) -> np.ndarray:
        """(4, 4) current pose of the hand's grasp frame in the world."""
        q = self._hand_qpos
        return make_transform(matrix_from_quaternion(self.data.qpos[q + 3 : q + 7]), self.data.qpos[q : q + 3])
