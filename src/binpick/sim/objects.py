"""Objects to pick: procedural shape families, a train / test split, and users' own meshes.

Named sets
----------
``train`` ("trained objects")
    Instances of the families box, cylinder, sphere, capsule, ellipsoid, L piece, T piece and flat
    plate, drawn from instance seeds in [0, 1_000_000).
``test`` ("unknown objects")
    The same families from instance seeds in [1_000_000, 2_000_000), plus three families that never
    occur in training: cross, dumbbell and wedge.  No instance is in both sets.
``flat``
    Flat plates only (train seeds): the paper's camera-orientation experiment.
a folder
    Every ``.obj`` / ``.stl`` file in it (see :func:`load_mesh_object`).
``pybullet-train`` / ``pybullet-test``
    The 1,000 procedural meshes shipped in the ``pybullet`` wheel (``pybullet_data/random_urdfs``),
    split 900 / 100 by their number, when ``pybullet`` is installed (never required).

Every object is a list of convex parts (MuJoCo primitives or convex meshes) with a size that fits
the gripper: its smallest horizontal extent is at most 6 cm.  All lengths in metres.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ConfigError, MeshError, UsageError

__all__ = [
    "Part",
    "ObjectSpec",
    "ObjectSet",
    "object_set",
    "load_mesh_object",
    "MeshError",
    "TRAIN_FAMILIES",
    "TEST_ONLY_FAMILIES",
]

TRAIN_FAMILIES = ("box", "cylinder", "sphere", "capsule", "ellipsoid", "l_piece", "t_piece", "flat")
TEST_ONLY_FAMILIES = ("cross", "dumbbell", "wedge")
_TEST_SEED_OFFSET = 1_000_000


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


def _quat_about(axis: str, angle: float) -> tuple[float, float, float, float]:
    half = angle / 2.0
    vector = {"x": (1, 0, 0), "y": (0, 1, 0), "z": (0, 0, 1)}[axis]
    return (math.cos(half), *(math.sin(half) * v for v in vector))


def _make(family: str, rng: np.random.Generator) -> tuple[Part, ...]:
    u = rng.uniform
    if family == "box":
        return (Part("box", (u(0.01, 0.03), u(0.01, 0.025), u(0.008, 0.025))),)
    if family == "cylinder":
        return (Part("cylinder", (u(0.01, 0.025), u(0.012, 0.035))),)
    if family == "sphere":
        return (Part("sphere", (u(0.014, 0.028),)),)
    if family == "capsule":
        return (Part("capsule", (u(0.008, 0.018), u(0.015, 0.035))),)
    if family == "ellipsoid":
        return (Part("ellipsoid", (u(0.015, 0.03), u(0.01, 0.022), u(0.008, 0.018))),)
    if family == "flat":
        return (Part("box", (u(0.02, 0.04), u(0.015, 0.03), u(0.003, 0.006))),)
    if family == "l_piece":
        length, width, thick = u(0.025, 0.04), u(0.007, 0.012), u(0.008, 0.015)
        return (
            Part("box", (length, width, thick), (0.0, 0.0, 0.0)),
            Part("box", (width, 0.6 * length, thick), (length - width, 0.6 * length + width, 0.0)),
        )
    if family == "t_piece":
        length, width, thick = u(0.025, 0.04), u(0.007, 0.012), u(0.008, 0.015)
        return (
            Part("box", (length, width, thick), (0.0, 0.0, 0.0)),
            Part("box", (width, 0.7 * length, thick), (0.0, -0.7 * length - width, 0.0)),
        )
    if family == "cross":
        length, width, thick = u(0.025, 0.035), u(0.006, 0.01), u(0.008, 0.014)
        return (Part("box", (length, width, thick)), Part("box", (width, length, thick)))
    if family == "dumbbell":
        radius, half = u(0.012, 0.018), u(0.02, 0.03)
        return (
            Part("sphere", (radius,), (-half, 0.0, 0.0)),
            Part("sphere", (radius,), (half, 0.0, 0.0)),
            Part("cylinder", (0.45 * radius, half), quat=_quat_about("y", math.pi / 2)),
        )
    if family == "wedge":
        length, width, height = u(0.02, 0.035), u(0.015, 0.025), u(0.015, 0.03)
        vertices = [
            (-length, -width, 0.0),
            (length, -width, 0.0),
            (-length, width, 0.0),
            (length, width, 0.0),
            (-length, -width, height),
            (-length, width, height),
        ]
        centroid = np.mean(vertices, axis=0)
        return (Part("mesh", vertices=tuple(tuple(float(c) for c in v - centroid) for v in vertices)),)
    raise ConfigError(f"unknown object family {family!r}")


def procedural_object(family: str, instance_seed: int) -> ObjectSpec:
    """The deterministic instance ``instance_seed`` of a family."""
    rng = np.random.default_rng([instance_seed, sum(family.encode())])
    parts = _make(family, rng)
    rgba = (*(float(v) for v in rng.uniform(0.2, 0.95, 3)), 1.0)
    return ObjectSpec(f"{family}-{instance_seed}", family, parts, float(rng.uniform(300, 800)), 0.9, rgba)


@dataclass(frozen=True)
class ObjectSet:
    """A named set of objects that scenes draw from (see the module docstring)."""

    name: str
    families: tuple[str, ...] = ()
    seed_range: tuple[int, int] = (0, _TEST_SEED_OFFSET)
    fixed: tuple[ObjectSpec, ...] = field(default=(), compare=False)
    """Explicit objects (user meshes, or a test's own): drawn from instead of the families."""

    def sample(self, rng: np.random.Generator, count: int) -> list[ObjectSpec]:
        """``count`` objects: random families and instance seeds, or draws from ``fixed``."""
        if self.fixed:
            return [self.fixed[int(i)] for i in rng.integers(0, len(self.fixed), count)]
        families = rng.choice(len(self.families), count)
        seeds = rng.integers(*self.seed_range, count)
        return [procedural_object(self.families[f], int(s)) for f, s in zip(families, seeds)]


def object_set(name: str | os.PathLike) -> ObjectSet:
    """Resolve a set name (``train``, ``test``, ``flat``, ``pybullet-*``) or a mesh folder."""
    name_str = str(name)
    if name_str == "train":
        return ObjectSet("train", TRAIN_FAMILIES, (0, _TEST_SEED_OFFSET))
    if name_str == "test":
        return ObjectSet("test", TRAIN_FAMILIES + TEST_ONLY_FAMILIES, (_TEST_SEED_OFFSET, 2 * _TEST_SEED_OFFSET))
    if name_str == "flat":
        return ObjectSet("flat", ("flat",), (0, _TEST_SEED_OFFSET))
    if name_str in ("pybullet-train", "pybullet-test"):
        return _pybullet_set(name_str)
    path = Path(name_str)
    if path.is_dir():
        files = sorted(p for p in path.iterdir() if p.suffix.lower() in (".obj", ".stl"))
        if not files:
            raise MeshError(f"{path}: no .obj or .stl files in this folder")
        return ObjectSet(f"meshes:{path}", fixed=tuple(load_mesh_object(f) for f in files))
    raise ConfigError(
        f"unknown object set {name_str!r}: use train, test, flat, pybullet-train, pybullet-test or a folder of meshes"
    )


# ------------------------------------------------------------------------------- user meshes

MESH_UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001}
_PLAUSIBLE_EXTENT = (0.005, 0.3)  # [m] largest side of a graspable part


def _load_properties(path: Path) -> dict:
    """Per-object file ``NAME.json`` beside ``NAME.obj``: unit, mass or density, friction."""
    sidecar = path.with_suffix(".json")
    if not sidecar.exists():
        return {}
    try:
        data = json.loads(sidecar.read_text())
    except json.JSONDecodeError as error:
        raise MeshError(f"{sidecar}: not valid JSON ({error})") from None
    allowed = {"unit", "mass", "density", "friction"}
    unknown = set(data) - allowed
    if unknown:
        raise MeshError(f"{sidecar}: unknown key(s) {sorted(unknown)}; allowed: {sorted(allowed)}")
    return data


def load_mesh_object(
    path: str | os.PathLike, unit: str = "m", density: float = 500.0, friction: float = 0.9, max_parts: int = 16
) -> ObjectSpec:
    """A user mesh as an object of convex parts.

    The mesh must be watertight.  Its unit is ``unit`` (``m``, ``cm`` or ``mm``) unless the
    side-car file ``NAME.json`` says otherwise (``{"unit": "mm", "mass": 0.05, "friction": 0.8}``);
    a mesh whose largest extent is outside 5 mm - 30 cm in that unit is refused as implausible.  It
    is split into connected components; each component that is not close to convex is decomposed
    with CoACD when the ``coacd`` package is installed, else replaced by its convex hull.  The
    object's origin is its centre of volume.  Needs ``trimesh``.  Errors name the file.
    """
    path = Path(path)
    try:
        import trimesh
    except ImportError:  # pragma: no cover - trimesh comes with the sim extra
        raise MeshError("loading meshes needs the trimesh package (pip install 'binpick[sim]')") from None
    properties = _load_properties(path)
    unit = properties.get("unit", unit)
    if unit not in MESH_UNITS:
        raise MeshError(f"{path}: unknown unit {unit!r}; use one of {sorted(MESH_UNITS)}")
    try:
        mesh = trimesh.load(path, force="mesh", process=True)
    except Exception as error:  # trimesh raises many kinds
        raise MeshError(f"{path}: could not be read as a mesh ({type(error).__name__}: {error})") from None
    if mesh.vertices.size == 0 or len(mesh.faces) == 0:
        raise MeshError(f"{path}: the mesh is empty")
    if not mesh.is_watertight:
        raise MeshError(
            f"{path}: the mesh is not watertight (it has holes or open edges); close it first, "
            "for example with trimesh.repair.fill_holes or a mesh editor"
        )
    mesh.apply_scale(MESH_UNITS[unit])
    extent = float(mesh.extents.max())
    low, high = _PLAUSIBLE_EXTENT
    if not low <= extent <= high:
        raise MeshError(
            f"{path}: largest extent {extent:.4g} m in unit {unit!r} is implausible for a graspable "
            f"object ({low}-{high} m); is the unit right? (set it in {path.with_suffix('.json').name})"
        )
    mesh.apply_translation(-mesh.center_mass)
    hulls = [h for component in mesh.split(only_watertight=False) for h in _convex_parts(component, path, max_parts)]
    if not hulls:
        raise MeshError(f"{path}: convex decomposition gave no parts")
    parts = tuple(
        Part("mesh", vertices=tuple(tuple(float(c) for c in v) for v in np.asarray(h))) for h in hulls[:max_parts]
    )
    mass = properties.get("mass")
    if mass is not None:
        density = float(mass) / max(mesh.volume, 1e-12)
    return ObjectSpec(
        path.stem,
        "mesh",
        parts,
        float(properties.get("density", density)),
        float(properties.get("friction", friction)),
        (0.7, 0.7, 0.75, 1.0),
    )


def _convex_parts(component, path: Path, max_parts: int) -> list[np.ndarray]:
    """Vertex arrays (K, 3) [m] of the convex parts of one connected component of a mesh: its hull
    when it is nearly convex or CoACD is missing, else CoACD's decomposition."""
    hull = component.convex_hull
    if component.volume > 0 and hull.volume / component.volume < 1.15:
        return [hull.vertices]
    try:
        import coacd
    except ImportError:
        return [hull.vertices]
    try:
        pieces = coacd.run_coacd(
            coacd.Mesh(component.vertices, component.faces), threshold=0.05, max_convex_hull=max_parts
        )
    except Exception as error:
        raise MeshError(f"{path}: convex decomposition failed ({type(error).__name__}: {error})") from None
    return [np.asarray(vertices) for vertices, _ in pieces]


def _pybullet_set(name: str) -> ObjectSet:
    try:
        import pybullet_data
    except ImportError:
        raise UsageError(f"object set {name!r} needs the optional pybullet package (pip install pybullet)") from None
    folder = Path(pybullet_data.getDataPath()) / "random_urdfs"
    numbered = sorted((int(p.name), p) for p in folder.iterdir() if p.name.isdigit())
    chosen = [p for n, p in numbered if (n < 900) == (name == "pybullet-train")]
    objects = []
    for directory in chosen:
        meshes = sorted(directory.glob("*.obj"))
        if meshes:
            objects.append(_pybullet_object(meshes))
    return ObjectSet(name, fixed=tuple(objects))


def _pybullet_object(meshes: list[Path]) -> ObjectSpec:
    """The random_urdfs come already split into convex parts; they are modelled in centimetres."""
    import trimesh

    parts = []
    for mesh_path in meshes:
        if "_coll" not in mesh_path.stem and len(meshes) > 1:
            continue
        mesh = trimesh.load(mesh_path, force="mesh")
        for component in mesh.split(only_watertight=False):
            parts.append(
                Part("mesh", vertices=tuple(tuple(float(c) for c in v) for v in component.convex_hull.vertices))
            )
    vertices = np.concatenate([np.asarray(p.vertices) for p in parts])
    scale = 0.06 / max(float(np.ptp(vertices, axis=0).max()), 1e-9)  # fit the gripper: 6 cm largest side
    centre = vertices.mean(axis=0)
    parts = [
        Part("mesh", vertices=tuple(tuple(float(c) for c in (np.asarray(v) - centre) * scale) for v in p.vertices))
        for p in parts
    ]
    return ObjectSpec(meshes[0].parent.name, "pybullet", tuple(parts))
