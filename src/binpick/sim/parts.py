"""What an object is made of: convex parts (:class:`Part`) and the rigid object they form (:class:`ObjectSpec`)."""

from __future__ import annotations

from dataclasses import dataclass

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
