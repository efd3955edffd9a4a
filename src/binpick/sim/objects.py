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
    Every ``.obj`` / ``.stl`` file in it, and every sub-folder with a URDF (its collision meshes;
    see :mod:`binpick.sim.meshes`).
``ycb`` (held out: evaluation only)
    16 scanned YCB objects as convex decompositions (``binpick/sim/assets/ycb``, SOURCE.md there
    says where from and under which licences), 4-33 cm; never drawn in training
    (:data:`HELD_OUT_SETS`).
several joined by ``+`` (``train+pybullet-train``)
    Each object is drawn from one of them, chosen uniformly.
``pybullet-train`` / ``pybullet-test``
    The 1,000 procedural meshes shipped in the ``pybullet`` wheel (``pybullet_data/random_urdfs``),
    split 900 / 100 by their number, when ``pybullet`` is installed (never required).

Every object is a list of convex parts (MuJoCo primitives or convex meshes) with a size that fits
the gripper: its smallest horizontal extent is at most 6 cm.  All lengths in metres.
"""

from __future__ import annotations

import functools
import math
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ConfigError, MeshError, UsageError
from .meshes import convex_hulls, load_mesh_folder, load_mesh_object
from .parts import ObjectSpec, Part

__all__ = [
    "Part",
    "ObjectSpec",
    "ObjectSet",
    "object_set",
    "load_mesh_object",
    "load_mesh_folder",
    "MeshError",
    "TRAIN_FAMILIES",
    "HELD_OUT_SETS",
    "TEST_ONLY_FAMILIES",
]

HELD_OUT_SETS = ("ycb",)
"""Object sets kept out of training (a learning run refuses them): public sets made by others, to
measure what a model does on objects from outside this project's generator."""
TRAIN_FAMILIES = ("box", "cylinder", "sphere", "capsule", "ellipsoid", "l_piece", "t_piece", "flat")
TEST_ONLY_FAMILIES = ("cross", "dumbbell", "wedge")
_TEST_SEED_OFFSET = 1_000_000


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
    members: tuple["ObjectSet", ...] = field(default=(), compare=False)
    """Sets drawn from instead, each object from one of them chosen uniformly (``train+ycb``)."""

    def sample(self, rng: np.random.Generator, count: int) -> list[ObjectSpec]:
        """``count`` objects: random families and instance seeds, or draws from ``fixed`` or ``members``."""
        if self.members:
            chosen = rng.integers(0, len(self.members), count)
            return [self.members[int(i)].sample(rng, 1)[0] for i in chosen]
        if self.fixed:
            return [self.fixed[int(i)] for i in rng.integers(0, len(self.fixed), count)]
        families = rng.choice(len(self.families), count)
        seeds = rng.integers(*self.seed_range, count)
        return [procedural_object(self.families[f], int(s)) for f, s in zip(families, seeds)]


def object_set(name: str | os.PathLike) -> ObjectSet:
    """Resolve a set name (``train``, ``test``, ``flat``, ``ycb``, ``pybullet-*``), a mesh folder,
    or several joined by ``+`` (each object drawn from one of them).  Sets are loaded once per
    process (a randomized cell per episode asks again every episode)."""
    return _object_set(str(name))


@functools.lru_cache(maxsize=32)
def _object_set(name_str: str) -> ObjectSet:
    if "+" in name_str and not Path(name_str).exists():
        names = name_str.split("+")
        return ObjectSet(name_str, members=tuple(object_set(n) for n in names))
    if name_str == "train":
        return ObjectSet("train", TRAIN_FAMILIES, (0, _TEST_SEED_OFFSET))
    if name_str == "test":
        return ObjectSet("test", TRAIN_FAMILIES + TEST_ONLY_FAMILIES, (_TEST_SEED_OFFSET, 2 * _TEST_SEED_OFFSET))
    if name_str == "flat":
        return ObjectSet("flat", ("flat",), (0, _TEST_SEED_OFFSET))
    if name_str in ("pybullet-train", "pybullet-test"):
        return _pybullet_set(name_str)
    if name_str == "ycb":
        return ObjectSet("ycb", fixed=load_mesh_folder(Path(__file__).parent / "assets" / "ycb"))
    path = Path(name_str)
    if path.is_dir():
        return ObjectSet(f"meshes:{path}", fixed=load_mesh_folder(path))
    raise ConfigError(
        f"unknown object set {name_str!r}: use train, test, flat, ycb, pybullet-train, pybullet-test "
        "or a folder of meshes"
    )


def _pybullet_set(name: str) -> ObjectSet:
    try:
        import pybullet_data
    except ImportError:
        raise UsageError(f"object set {name!r} needs the optional pybullet package (pip install pybullet)") from None
    folder = Path(pybullet_data.getDataPath()) / "random_urdfs"
    numbered = sorted((int(p.name), p) for p in folder.iterdir() if p.name.isdigit())
    chosen = [p for n, p in numbered if (n < 900) == (name == "pybullet-train")]
    objects, broken = [], []
    for directory in chosen:
        meshes = sorted(directory.glob("*.obj"))
        try:
            objects.append(_pybullet_object(meshes))
        except MeshError:  # the wheel ships a few meshes without a volume (NaN vertices)
            broken.append(directory.name)
    if broken:
        message = f"object set {name!r}: {len(broken)} of its meshes cannot be loaded, left out: {broken}"
        warnings.warn(message, stacklevel=3)
    return ObjectSet(name, fixed=tuple(objects))


def _pybullet_object(meshes: list[Path]) -> ObjectSpec:
    """The random_urdfs come already split into convex parts (their ``_coll`` meshes where there are
    several files); they are scaled to fit the gripper: 6 cm largest side."""
    chosen = [m for m in meshes if "_coll" in m.stem or len(meshes) == 1] or meshes
    hulls = [hull for mesh_path in chosen for hull in convex_hulls(mesh_path)]
    vertices = np.concatenate(hulls)
    scale = 0.06 / max(float(np.ptp(vertices, axis=0).max()), 1e-9)
    centre = vertices.mean(axis=0)
    parts = tuple(Part("mesh", vertices=tuple(tuple(float(c) for c in (v - centre) * scale) for v in h)) for h in hulls)
    return ObjectSpec(meshes[0].parent.name, "pybullet", parts)
