"""The simulated RGBD camera: OpenGL (EGL / OSMesa) or ray-cast rendering, and depth noise.

The camera produces the same :class:`~binpick.frame.RGBDFrame` (intrinsics, ``T_world_cam``) as
a real one, so the planner cannot tell them apart.  OpenGL rendering needs square pixels and a
centred principal point (MuJoCo's camera model); the ray-cast backend (``mj_multiRay``, no OpenGL)
takes any pinhole intrinsics and agrees with OpenGL to below a micrometre.
"""

from __future__ import annotations

import math
import warnings

import cv2
import mujoco
import numpy as np

from ..camera import Camera, Intrinsics
from ..errors import ConfigError, UsageError
from ..frame import RGBDFrame
from .scene import DepthNoise, SimConfig, camera_pose

__all__ = ["SimCamera", "apply_depth_noise", "clustered_holes"]

_DRAWN_GROUPS = np.array([1, 1, 1, 0, 0, 0], dtype=np.uint8)
"""The geom groups a camera sees (OpenGL's default, :class:`mujoco.MjvOption`)."""


def _gl_compatible(intrinsics: Intrinsics) -> bool:
    return (
        math.isclose(intrinsics.fx, intrinsics.fy, rel_tol=1e-9)
        and math.isclose(intrinsics.cx, (intrinsics.width - 1) / 2.0, abs_tol=1e-6)
        and math.isclose(intrinsics.cy, (intrinsics.height - 1) / 2.0, abs_tol=1e-6)
    )


def apply_depth_noise(depth: np.ndarray, fx: float, noise: DepthNoise, rng: np.random.Generator) -> np.ndarray:
    """A noisy copy of an exact depth image (H, W) float32 [m] (NaN = missing); see :class:`DepthNoise`."""
    if not noise.enabled:
        return depth.copy()
    out = depth.astype(np.float32, copy=True)
    valid = np.isfinite(out)
    sigma = noise.sigma_0 + noise.sigma_2 * np.where(valid, out, 0.0) ** 2
    out += (rng.standard_normal(out.shape) * sigma).astype(np.float32)
    missing = rng.random(out.shape) < noise.dropout
    # Depth jumps between horizontal and vertical neighbours.
    jump = np.zeros(out.shape, dtype=bool)
    filled = np.where(valid, depth, np.inf)
    with np.errstate(invalid="ignore"):  # inf - inf (two missing neighbours) is no jump
        horizontal = np.abs(np.diff(filled, axis=1)) > noise.edge_jump
        vertical = np.abs(np.diff(filled, axis=0)) > noise.edge_jump
    jump[:, 1:] |= horizontal
    jump[:, :-1] |= horizontal
    jump[1:] |= vertical
    jump[:-1] |= vertical
    missing |= jump & (rng.random(out.shape) < noise.edge_dropout)
    if noise.flying_pixels > 0:
        _fly(out, depth, jump & ~missing & (rng.random(out.shape) < noise.flying_pixels), rng)
    if noise.hole_fraction > 0:
        missing |= clustered_holes(out.shape, noise.hole_fraction, noise.hole_size, rng)
    # Stereo shadows: where the surface steps down (near -> far) towards +u, the second view,
    # `baseline` to the +x side, cannot see a band behind the edge.
    near, far = depth[:, :-1], depth[:, 1:]
    step = np.isfinite(near) & np.isfinite(far) & (far - near > noise.edge_jump)
    rows, cols = np.nonzero(step)
    widths = np.ceil(fx * noise.baseline * (1.0 / near[rows, cols] - 1.0 / far[rows, cols])).astype(int)
    for row, col, width in zip(rows, cols, widths):
        missing[row, col + 1 : col + 1 + width] = True
    out[missing] = np.nan
    return out


def clustered_holes(shape: tuple[int, int], fraction: float, size: float, rng: np.random.Generator) -> np.ndarray:
    """(H, W) bool: blobs about ``size`` pixels across covering ``fraction`` of the image.

    A coarse uniform field (one value per ``size`` pixels) is upsampled smoothly and thresholded at
    its ``fraction`` quantile, so the holes are connected regions of varied shape, not speckle.
    """
    rows, cols = shape
    coarse = rng.random((max(2, int(math.ceil(rows / size)) + 1), max(2, int(math.ceil(cols / size)) + 1)))
    field = cv2.resize(coarse.astype(np.float32), (cols, rows), interpolation=cv2.INTER_CUBIC)
    threshold = np.partition(field.ravel(), int(fraction * (field.size - 1)))[int(fraction * (field.size - 1))]
    return field < threshold if fraction < 1 else np.ones(shape, dtype=bool)


def _fly(out: np.ndarray, depth: np.ndarray, chosen: np.ndarray, rng: np.random.Generator) -> None:
    """Give the ``chosen`` (H, W) edge pixels of ``out`` a depth [m] between the nearest and the
    farthest of their four neighbours in the exact ``depth`` (in place)."""
    padded = np.pad(np.where(np.isfinite(depth), depth, np.nan), 1, constant_values=np.nan)
    neighbours = np.stack([padded[:-2, 1:-1], padded[2:, 1:-1], padded[1:-1, :-2], padded[1:-1, 2:]])
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN neighbourhoods: left as they are
        near, far = np.nanmin(neighbours, axis=0), np.nanmax(neighbours, axis=0)
    chosen = chosen & np.isfinite(near) & np.isfinite(far)
    mix = rng.random(int(chosen.sum())).astype(np.float32)
    out[chosen] = near[chosen] + mix * (far[chosen] - near[chosen])


class SimCamera:
    """Renders RGBD frames of a MuJoCo model's ``rgbd`` camera."""

    def __init__(self, model: mujoco.MjModel, config: SimConfig):
        self.model = model
        self.config = config
        self.camera = Camera(config.intrinsics, camera_pose(config))
        self.camera_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "rgbd")
        backend = config.camera_backend
        self._renderer = None
        if backend in ("auto", "egl", "osmesa"):
            if not _gl_compatible(config.intrinsics):
                if backend != "auto":
                    raise ConfigError(
                        "OpenGL rendering needs fx == fy and a centred principal point; "
                        "use camera_backend='raycast' for these intrinsics"
                    )
            else:
                try:
                    self._renderer = mujoco.Renderer(model, config.intrinsics.height, config.intrinsics.width)
                except Exception as error:  # no GL context: EGL/OSMesa missing or broken
                    if backend != "auto":
                        raise UsageError(f"OpenGL rendering ({backend}) is not available: {error}") from error
        self.backend = "opengl" if self._renderer is not None else "raycast"
        if self._renderer is None:
            self._rays_cam = config.intrinsics.rays().reshape(-1, 3).astype(np.float64)
            self._ray_norm = np.linalg.norm(self._rays_cam, axis=1)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def render(self, data: mujoco.MjData, rng: np.random.Generator | None = None) -> RGBDFrame:
        """An RGBD frame of the current state; depth noise applied when enabled and ``rng`` given."""
        if self._renderer is not None:
            self._renderer.disable_depth_rendering()
            self._renderer.update_scene(data, self.camera_id)
            color = self._renderer.render().copy()
            self._renderer.enable_depth_rendering()
            self._renderer.update_scene(data, self.camera_id)
            depth = self._renderer.render().astype(np.float32)
            depth[depth >= 0.99 * self.model.vis.map.zfar * self.model.stat.extent] = np.nan
        else:
            depth, color = self._raycast(data)
        if rng is not None:
            depth = apply_depth_noise(depth, self.config.intrinsics.fx, self.config.noise, rng)
        depth[~np.isfinite(depth) | (depth <= 0)] = np.nan
        return RGBDFrame(depth, self.camera, color)

    def render_rgb(self, data: mujoco.MjData) -> np.ndarray:
        """(H, W, 3) uint8 colour image only (for videos); from the ray caster without OpenGL."""
        if self._renderer is None:
            return self._raycast(data)[1]
        self._renderer.disable_depth_rendering()
        self._renderer.update_scene(data, self.camera_id)
        return self._renderer.render().copy()

    def _raycast(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        T = self.camera.T_world_cam
        directions = (self._rays_cam / self._ray_norm[:, None]) @ T[:3, :3].T
        count = directions.shape[0]
        distance = np.empty(count)
        geom = np.empty(count, dtype=np.int32)
        # Only the camera's view matters: exclude nothing but the invisible mocap target and the
        # geom groups OpenGL does not draw either (3-5: an arm's collision links).
        origin, rays = T[:3, 3].copy(), directions.ravel().copy()
        mujoco.mj_multiRay(self.model, data, origin, rays, _DRAWN_GROUPS, 1, -1, geom, distance, None, count, 10.0)
        depth = np.where(distance >= 0, distance / self._ray_norm, np.nan).astype(np.float32)
        rgba = np.vstack([self.model.geom_rgba, [[0, 0, 0, 1]]])
        color = (np.clip(rgba[np.where(geom >= 0, geom, -1), :3], 0, 1) * 255).astype(np.uint8)
        height, width = self.config.intrinsics.shape
        return depth.reshape(height, width), color.reshape(height, width, 3)
