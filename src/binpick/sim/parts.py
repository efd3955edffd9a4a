"""What an object is made of: convex parts (:class:`Part`) and the rigid object they form (:class:`ObjectSpec`)."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

__all__ = ["Part", "ObjectSpec"]


@dataclass(frozen=True)
class Part:
    """One convex piece of an object, in the object's body frame.

    ``kind`` is a MuJoCo geom type (box, cylinder, sphere, capsule, ellipsoid) with MuJoCo's
    ``size`` semantics (half sizes / radii / half lengths [m]), or ``mesh`` with ``vertices``
    (N, 3) [m] of a convex hull.
    """

    kind: str
    size: tuple[float, ...] = ()
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    vertices: tuple[tuple[float, float, float], ...] | None = None


@dataclass(frozen=True)
class ObjectSpec:
    """A rigid object: convex parts, density [kg/m^3], sliding friction, colour."""

    name: str
    family: str
    parts: tuple[Part, ...]
    density: float = 500.0
    friction: float = 0.9
    rgba: tuple[float, float, float, float] = (0.8, 0.3, 0.2, 1.0)

    def resized(self, scale: float) -> "ObjectSpec":
        """The same object ``scale`` times as large (density and friction kept)."""
        if scale == 1.0:
            return self
        parts = tuple(
            Part(
                p.kind,
                tuple(scale * v for v in p.size),
                tuple(scale * v for v in p.pos),
                p.quat,
                None if p.vertices is None else tuple(tuple(scale * c for c in v) for v in p.vertices),
            )
            for p in self.parts
        )
        return replace(self, parts=parts)

    @property
    def extents(self) -> np.ndarray:
        """(3,) float sides [m] of the axis-aligned box around every part, in the body frame."""
        corners = np.concatenate([_part_corners(part) for part in self.parts])
        return np.ptp(corners, axis=0)

    @property
    def radius(self) -> float:
        """Radius [m] of a sphere about the body origin that contains every part (for spacing)."""
        radius = 0.0
        for part in self.parts:
            if part.kind == "mesh":
                extent = float(np.linalg.norm(np.asarray(part.vertices), axis=1).max())
            else:
                extent = float(np.linalg.norm(part.size)) if part.kind in ("box", "ellipsoid") else sum(part.size)
            radius = max(radius, float(np.linalg.norm(part.pos)) + extent)
        return radius


def _part_corners(part: Part) -> np.ndarray:
    """(K, 3) points [m] whose box contains ``part`` in the body frame: a mesh's vertices, else the
    8 corners of the primitive's own box, turned by its ``quat`` and moved to its ``pos``."""
    if part.kind == "mesh":
        return np.asarray(part.vertices, dtype=float)
    size = part.size
    if part.kind in ("box", "ellipsoid"):
        half = size
    elif part.kind == "sphere":
        half = (size[0],) * 3
    else:  # cylinder, capsule: radius, half length along z (a capsule's caps beyond it)
        half = (size[0], size[0], size[1] + (size[0] if part.kind == "capsule" else 0.0))
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * np.asarray(half)
    w, x, y, z = part.quat
    rotation = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )
    return corners @ rotation.T + np.asarray(part.pos)
