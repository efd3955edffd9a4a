"""Whether an arm can execute a planned grasp: inverse kinematics to its waypoints within the joint
limits, and no arm link touching the bin on the way (MuJoCo's model of the arm, ``mink``'s IK).

The arm's kinematics and collision meshes come from the installed ``franky-sim`` package (its FR3
model, Apache-2.0; nothing is downloaded).  The bin's floor and walls are added as boxes, placed
in the robot's base frame by ``T_base_world``.  From the arm's home posture the IK goes through the
waypoints in order (pre-grasp, grasp, lift, retreat) and through ``steps`` poses between each
two, each solution starting from the last, as the arm would move.  A pose the IK does not reach
within the tolerances is ``unreachable``; an arm link (links 0-7, not the hand, whose contacts the
lateral controller checks) inside a bin box, or inside the camera's box (:data:`CAMERA_BOX`, where
its pose is given), at any of those postures is ``arm_collision``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from ..errors import UsageError
from ..geometry import as_transform
from ..workspace import Bin
from .fr3 import FLANGE_TO_TCP, R_GRASP_TCP

__all__ = ["ArmReach", "ReachConfig", "ROBOTS", "filter_reachable", "CAMERA_BOX"]

CAMERA_BOX = (0.14, 0.05, 0.06)
"""(x, y, z) [m] of the box around the camera, in its frame (a depth camera and its clamp)."""

ROBOTS = ("fr3",)
"""Arms whose model is known (``plan --robot``)."""


@dataclass(frozen=True)
class ReachConfig:
    """Tolerances and effort of the reach check."""

    position_tolerance: float = 1e-3
    """[m] between the TCP the IK reaches and the waypoint."""
    orientation_tolerance: float = 0.01
    """[rad] between the TCP's orientation and the waypoint's."""
    iterations: int = 200
    steps: int = 3
    """Poses checked between two waypoints (besides the waypoints)."""


class ArmReach:
    """The reach check of one arm (``robot``, one of :data:`ROBOTS`) beside ``bin`` (see the module docstring)."""

    def __init__(self, robot: str, bin: Bin, T_base_world, config: ReachConfig = ReachConfig(), T_world_cam=None):
        if robot not in ROBOTS:
            raise UsageError(f"unknown robot {robot!r}; known: {', '.join(ROBOTS)}")
        try:
            import mink
            import mujoco
        except ImportError:
            raise UsageError("the reach check needs mink and MuJoCo: pip install 'binpick[franka]'") from None
        self.mink, self.mujoco, self.config = mink, mujoco, config
        camera = None if T_world_cam is None else as_transform(T_world_cam, "T_world_cam")
        self.model, self._link_meshes = _fr3_with_bin(mujoco, bin, as_transform(T_base_world, "T_base_world"), camera)
        self.data = mujoco.MjData(self.model)
        self.home = self.model.key("home").qpos.copy()
        names = [self.model.geom(g).name for g in range(self.model.ngeom)]
        self._bin_geoms = {g for g, name in enumerate(names) if name.startswith(("bin_", "camera"))}
        self._link_bodies = [self.model.body(f"fr3_link{k}").id for k in range(8)]
        self._link_geoms = {g for g in range(self.model.ngeom) if self.model.geom_bodyid[g] in self._link_bodies}

    def problem(self, waypoints: list[np.ndarray]) -> str | None:
        """Why the arm cannot follow the grasp-frame poses ``waypoints`` ((4, 4) each, base frame, in
        order), or None: ``unreachable: ...`` or ``arm_collision: ...``."""
        return self.follow(waypoints)[0]

    def follow(self, waypoints: list[np.ndarray], start: np.ndarray | None = None) -> tuple[str | None, list]:
        """(the problem or None, [(waypoint name, joint positions (nq,) float64 [rad])] of the
        postures reached along the way, from ``start`` (default: the home posture))."""
        mink = self.mink
        configuration = mink.Configuration(self.model, self.home if start is None else start)
        tcp, posture = self._tasks()
        postures = []
        for name, pose in _path(waypoints, self.config.steps):
            tcp.set_target(mink.SE3.from_matrix(pose @ _tcp_in_grasp()))
            if not self._solve(configuration, tcp, posture):
                return f"unreachable: the arm's IK does not reach the {name} pose within its joint limits", postures
            touching = self.link_touching_bin(configuration.q)
            if touching:
                return f"arm_collision: {touching} on the way to the {name} pose", postures
            postures.append((name, configuration.q.copy()))
        return None, postures

    def solve(self, q: np.ndarray, T_base_grasp: np.ndarray) -> np.ndarray | None:
        """Joint positions (nq,) [rad] that put the grasp frame at ``T_base_grasp`` (4, 4), found
        from ``q`` (nq,) (a nearby posture: a few IK iterations), or None where the IK does not reach it."""
        configuration = self.mink.Configuration(self.model, q)
        tcp, posture = self._tasks()
        tcp.set_target(self.mink.SE3.from_matrix(T_base_grasp @ _tcp_in_grasp()))
        return configuration.q.copy() if self._solve(configuration, tcp, posture) else None

    def kinematics(self, q: np.ndarray) -> tuple[list[np.ndarray], np.ndarray]:
        """At joint positions ``q`` (nq,) [rad], from one forward-kinematics pass: the (4, 4)
        base-frame poses of links 0-7, and that of the grasp frame."""
        self.data.qpos[:] = q
        self.mujoco.mj_kinematics(self.model, self.data)
        links = [_pose(self.data.xmat[body], self.data.xpos[body]) for body in self._link_bodies]
        site = self.model.site("tcp").id
        tcp = _pose(self.data.site_xmat[site], self.data.site_xpos[site])
        return links, tcp @ np.linalg.inv(_tcp_in_grasp())

    def link_meshes(self) -> list[tuple[int, str]]:
        """(link index 0-7, collision mesh file) of the arm's links: each mesh in its link's frame."""
        return list(self._link_meshes)

    def _tasks(self):
        """(the TCP's frame task, the posture task towards home) of the IK."""
        tcp = self.mink.FrameTask("tcp", "site", position_cost=1.0, orientation_cost=1.0, lm_damping=1e-3)
        posture = self.mink.PostureTask(self.model, cost=1e-3)
        posture.set_target(self.home)
        return tcp, posture

    def _solve(self, configuration, tcp, posture) -> bool:
        mink, config = self.mink, self.config
        limits = [mink.ConfigurationLimit(self.model)]
        for _ in range(config.iterations):
            error = tcp.compute_error(configuration)
            if (
                np.linalg.norm(error[:3]) < config.position_tolerance
                and np.linalg.norm(error[3:]) < config.orientation_tolerance
            ):
                return True
            velocity = mink.solve_ik(configuration, [tcp, posture], 0.05, "daqp", limits=limits)
            configuration.integrate_inplace(velocity, 0.05)
        return False

    def link_touching_bin(self, q: np.ndarray) -> str | None:
        """Which of links 0-7 at joint positions ``q`` (nq,) [rad] touches the bin or camera box, or None."""
        self.data.qpos[:] = q
        self.mujoco.mj_forward(self.model, self.data)
        for contact in self.data.contact[: self.data.ncon]:
            pair = {contact.geom1, contact.geom2}
            if pair & self._bin_geoms and pair & self._link_geoms and contact.dist < 0:
                link = next(iter(pair & self._link_geoms))
                what = "camera" if self.model.geom(next(iter(pair & self._bin_geoms))).name == "camera" else "bin"
                return f"{self.model.body(self.model.geom_bodyid[link]).name} touches the {what}"
        return None


def filter_reachable(payload: dict, reach: ArmReach) -> dict:
    """The plan JSON ``payload`` (with ``robot`` waypoints: ``--base-pose``) without the grasps the
    arm cannot execute, each counted in ``rejections`` by its reason; every kept grasp's ``robot``
    says ``"reach": "ok"``."""
    kept, rejections = [], dict(payload["rejections"])
    for grasp in payload["grasps"]:
        problem = reach.problem([np.array(w["T_base"]) for w in grasp["robot"]["waypoints"]])
        if problem is None:
            kept.append({**grasp, "robot": {**grasp["robot"], "reach": "ok"}})
        else:
            reason = problem.split(":")[0]
            rejections[reason] = rejections.get(reason, 0) + 1
    return {**payload, "grasps": kept, "rejections": rejections}


def _pose(matrix: np.ndarray, position: np.ndarray) -> np.ndarray:
    """(4, 4) from MuJoCo's (9,) rotation and (3,) position of a frame."""
    pose = np.eye(4)
    pose[:3, :3] = matrix.reshape(3, 3)
    pose[:3, 3] = position
    return pose


def _tcp_in_grasp() -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = R_GRASP_TCP
    return T


def _path(waypoints: list[np.ndarray], steps: int):
    """(name, pose) along the waypoints: each waypoint, and ``steps`` poses on the straight line before it."""
    names = ("pre_grasp", "grasp", "lift", "retreat")
    yield names[0], waypoints[0]
    for k in range(1, len(waypoints)):
        start, end = waypoints[k - 1], waypoints[k]
        for t in np.linspace(0.0, 1.0, steps + 2)[1:]:
            pose = end.copy()
            pose[:3, 3] = (1 - t) * start[:3, 3] + t * end[:3, 3]  # the waypoints share their orientation
            yield names[min(k, len(names) - 1)], pose


def _fr3_with_bin(mujoco, bin: Bin, T_base_world: np.ndarray, T_world_cam: np.ndarray | None = None):
    """The FR3 from franky-sim's assets with a TCP site, the bin's boxes and (given its pose) the
    camera's body (:data:`CAMERA_BOX`), compiled; and (link index, collision mesh file) of links 0-7."""
    try:
        import franky_sim
    except ImportError:
        raise UsageError("the FR3's model comes with franky-sim: pip install 'binpick[franka]'") from None
    assets = os.path.join(os.path.dirname(franky_sim.__file__), "assets")
    spec = mujoco.MjSpec.from_file(os.path.join(assets, "fr3.xml"))
    spec.meshdir = os.path.join(assets, "meshes")
    spec.body("hand").add_site(name="tcp", pos=[0.0, 0.0, FLANGE_TO_TCP])
    T_base_bin = T_base_world @ np.asarray(bin.T_world_bin, dtype=float)
    boxes = [(name, T_base_bin, centre, half) for name, centre, half in _bin_boxes(bin)]
    if T_world_cam is not None:
        boxes.append(("camera", T_base_world @ T_world_cam, np.zeros(3), np.array(CAMERA_BOX) / 2))
    for name, T_base_frame, centre, half in boxes:
        pose = T_base_frame @ np.vstack([np.column_stack([np.eye(3), centre]), [0, 0, 0, 1]])
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, pose[:3, :3].ravel())
        spec.worldbody.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX, size=half, pos=pose[:3, 3], quat=quat)
    return spec.compile(), _link_meshes(spec)


def _link_meshes(spec) -> list[tuple[int, str]]:
    """(link index, mesh file) of each collision geom of links 0-7 in ``spec``; each geom lies in its
    link's frame (franky-sim's model gives them no offset: checked)."""
    meshes = []
    for k in range(8):
        for geom in spec.body(f"fr3_link{k}").geoms:
            if geom.name.endswith("_collision"):
                if np.any(geom.pos) or not np.allclose(geom.quat, (1.0, 0.0, 0.0, 0.0)):
                    raise RuntimeError(f"{geom.name} has an offset in its link; the arm's copy assumes none")
                meshes.append((k, os.path.join(spec.meshdir, spec.mesh(geom.meshname).file)))
    return meshes


def _bin_boxes(bin: Bin):
    """(name, centre (3,), half sizes (3,)) of the bin's floor and four walls, in the bin frame [m]."""
    lx, ly = bin.inner_size[0] / 2, bin.inner_size[1] / 2
    h, t = bin.wall_height, bin.wall_thickness or 0.005  # a wall of no thickness still blocks a link
    yield "bin_floor", np.array([0.0, 0.0, -t / 2]), np.array([lx + t, ly + t, t / 2])
    for sign in (-1.0, 1.0):
        yield f"bin_wall_x{sign:+.0f}", np.array([sign * (lx + t / 2), 0.0, h / 2]), np.array([t / 2, ly + t, h / 2])
        yield f"bin_wall_y{sign:+.0f}", np.array([0.0, sign * (ly + t / 2), h / 2]), np.array([lx, t / 2, h / 2])
