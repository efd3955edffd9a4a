"""Photos of a ChArUco board held by a robot flange, rendered by MuJoCo, for hand-eye calibration.

A fixed camera (eye-to-hand) looks at a board carried by a mocap body, the flange; the board sits
at a fixed offset on the flange that the calibration does not know.  Each photo is rendered at a
flange pose given in the base frame (the world here), with Gaussian pixel noise and a slight blur,
so that ``binpick.handeye`` can be checked against the camera pose MuJoCo was given.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import mujoco
import numpy as np

from ..camera import Intrinsics, look_at
from ..geometry import make_transform, quaternion_from_matrix, rot_x
from ..handeye.board import CharucoBoard

__all__ = ["BoardPhotos"]


def _vec(values) -> str:
    return " ".join(f"{v:.9g}" for v in values)


@dataclass
class BoardPhotos:
    """The scene: ``T_base_cam`` (OpenCV frame) and the board's unknown offset ``T_flange_board``."""

    intrinsics: Intrinsics = field(default_factory=lambda: Intrinsics(640, 480, 600.0, 600.0, 319.5, 239.5))
    board: CharucoBoard = field(default_factory=CharucoBoard)
    T_base_cam: np.ndarray = field(default_factory=lambda: look_at((0.55, -0.25, 0.75), (0.5, 0.0, 0.25)))
    T_flange_board: np.ndarray = field(default_factory=lambda: make_transform(rot_x(math.pi), (-0.1, -0.07, 0.01)))
    """Board frame in the flange: face away from the flange (its z into the board points back at it)."""
    noise_grey: float = 3.0
    """Standard deviation of the pixel noise [grey levels of 255]."""
    blur_px: float = 0.7

    def __post_init__(self) -> None:
        self._folder = tempfile.TemporaryDirectory(prefix="binpick-board-")
        texture = Path(self._folder.name) / "board.png"
        cv2.imwrite(str(texture), self.board.image(120))
        self.model = mujoco.MjModel.from_xml_string(self._xml(texture))
        self.data = mujoco.MjData(self.model)
        self.renderer = mujoco.Renderer(self.model, self.intrinsics.height, self.intrinsics.width)

    def _xml(self, texture: Path) -> str:
        width, height = self.board.size
        # The box's top face shows the texture; the board frame's origin is its corner (x, y along
        # the face, z into it), so the geom sits at half the board from that corner, facing -z.
        board_geom = make_transform(rot_x(math.pi), (width / 2, height / 2, 0.0))
        T_flange_geom = self.T_flange_board @ board_geom
        camera_quat = quaternion_from_matrix(self.T_base_cam[:3, :3] @ np.diag([1.0, -1.0, -1.0]))
        fovy = math.degrees(2.0 * math.atan(0.5 * self.intrinsics.height / self.intrinsics.fy))
        return f"""<mujoco model="board">
  <visual><global offwidth="{self.intrinsics.width}" offheight="{self.intrinsics.height}"/>
    <headlight ambient="0.6 0.6 0.6" diffuse="0.3 0.3 0.3"/><quality shadowsize="0"/></visual>
  <asset><texture name="board" type="2d" file="{texture}"/>
    <material name="board" texture="board" specular="0" shininess="0"/></asset>
  <worldbody>
    <camera name="eye" pos="{_vec(self.T_base_cam[:3, 3])}" quat="{_vec(camera_quat)}" fovy="{fovy:.9g}"/>
    <body name="flange" mocap="true">
      <geom type="box" pos="{_vec(T_flange_geom[:3, 3])}" quat="{_vec(quaternion_from_matrix(T_flange_geom[:3, :3]))}"
            size="{width / 2:.9g} {height / 2:.9g} 0.0005" material="board" contype="0" conaffinity="0"/>
      <geom type="box" pos="{_vec(T_flange_geom[:3, 3] - 0.002 * T_flange_geom[:3, 2])}"
            quat="{_vec(quaternion_from_matrix(T_flange_geom[:3, :3]))}" rgba="1 1 1 1"
            size="{width / 2 + 0.02:.9g} {height / 2 + 0.02:.9g} 0.0005" contype="0" conaffinity="0"/>
    </body>
  </worldbody>
</mujoco>"""

    def photo(self, T_base_flange: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """(H, W, 3) uint8 RGB photo with the flange at ``T_base_flange`` (4, 4) [m]."""
        self.data.mocap_pos[0] = T_base_flange[:3, 3]
        self.data.mocap_quat[0] = quaternion_from_matrix(T_base_flange[:3, :3])
        mujoco.mj_forward(self.model, self.data)
        self.renderer.update_scene(self.data, "eye")
        image = self.renderer.render().astype(np.float32)
        if self.blur_px > 0:
            image = cv2.GaussianBlur(image, (0, 0), self.blur_px)
        image += rng.normal(0.0, self.noise_grey, image.shape).astype(np.float32)
        return np.clip(image, 0, 255).round().astype(np.uint8)

    def close(self) -> None:
        self.renderer.close()
        self._folder.cleanup()
