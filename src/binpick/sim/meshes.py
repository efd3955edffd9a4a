"""Users' own object meshes: single meshes, pre-decomposed convex parts, open scans, URDF folders.

What a mesh file may hold, and what becomes of it (every piece ends as convex parts for MuJoCo):

- one closed mesh: split into connected components; a component close to convex becomes its hull,
  another is decomposed with CoACD when the ``coacd`` package is installed (else its hull);
- several objects (``o`` groups of an OBJ file), as convex decompositions such as V-HACD's or
  CoACD's are written: each group is a part as it is (its hull) when it is convex, else as above;
- an open scan (holes, open edges: not watertight) that is not convex: its convex hull, with a
  warning (a hole has no inside to decompose).

A folder given as an object set holds mesh files (``.obj``, ``.stl``), and sub-folders with one
URDF each (the usual layout of public object sets): the URDF's collision meshes with their
``scale``, its ``mass`` and ``lateral_friction``.  Lengths in a URDF are metres.  A mesh file's
unit is ``unit`` unless its side-car ``NAME.json`` says otherwise
(``{"unit": "mm", "mass": 0.05, "friction": 0.8}``).  A mesh whose largest extent lies outside
5 mm - 50 cm in that unit is refused as implausible; errors name the file.  Needs ``trimesh``.
"""

from __future__ import annotations

import json
import os
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from ..errors import MeshError
from .parts import ObjectSpec, Part

__all__ = ["load_mesh_object", "load_mesh_folder", "load_urdf_object", "convex_hulls", "MESH_UNITS"]

MESH_UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001}
_PLAUSIBLE_EXTENT = (0.005, 0.5)  # [m] largest side of a graspable object (a hammer is 0.33 m)
_CONVEX_TOLERANCE = 0.001  # [m] a piece whose every vertex lies this close to its hull is convex
_MAX_PARTS = 64
"""Convex parts kept per object (the largest by volume; a warning names what was dropped)."""


def _trimesh():
    try:
        import trimesh
    except ImportError:  # pragma: no cover - trimesh comes with the sim extra
        raise MeshError("loading meshes needs the trimesh package (pip install 'binpick[sim]')") from None
    return trimesh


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


def _pieces(path: Path, scale: np.ndarray) -> list:
    """The file's meshes, scaled by ``scale`` (3,): one per ``o`` group of an OBJ with several,
    else the connected components of the one mesh."""
    trimesh = _trimesh()
    try:
        loaded = trimesh.load(path, split_object=True, group_material=False, process=True)
    except Exception as error:  # trimesh raises many kinds
        raise MeshError(f"{path}: could not be read as a mesh ({type(error).__name__}: {error})") from None
    meshes = list(loaded.geometry.values()) if isinstance(loaded, trimesh.Scene) else [loaded]
    meshes = [m for m in meshes if isinstance(m, trimesh.Trimesh) and len(m.faces) and np.isfinite(m.vertices).all()]
    if not meshes:
        raise MeshError(f"{path}: the mesh is empty")
    for mesh in meshes:
        mesh.merge_vertices(merge_tex=True, merge_norm=True)  # texture seams must not split a surface
        mesh.apply_transform(np.diag([*scale, 1.0]))
    if len(meshes) == 1:
        return [c for c in meshes[0].split(only_watertight=False) if _solid(c.vertices)]
    return [m for m in meshes if _solid(m.vertices)]


def _solid(vertices: np.ndarray) -> bool:
    """Whether points (N, 3) span a volume (a hull can be built), not a point, line or plane."""
    return len(vertices) >= 4 and np.linalg.matrix_rank(np.asarray(vertices) - vertices[0], tol=1e-7) == 3


def _is_convex(piece) -> bool:
    """Whether every vertex and face centre of ``piece`` lies on the surface of its convex hull
    (within ``_CONVEX_TOLERANCE``): a piece of a convex decomposition, closed or not.  (Vertices
    alone can all lie on the hull of a ring: the inner rim on its caps.)"""
    from trimesh.triangles import closest_point

    hull = piece.convex_hull
    vertices = np.concatenate([piece.vertices, piece.triangles_center])
    triangles = np.asarray(hull.triangles)
    for start in range(0, len(vertices), 256):  # pairs of (vertex, hull triangle), in chunks
        chunk = vertices[start : start + 256]
        pairs = np.repeat(chunk, len(triangles), axis=0)
        nearest = closest_point(np.tile(triangles, (len(chunk), 1, 1)), pairs)
        distance = np.linalg.norm(nearest - pairs, axis=1).reshape(len(chunk), len(triangles)).min(axis=1)
        if distance.max() > _CONVEX_TOLERANCE:
            return False
    return True


def _convex_parts(piece, path: Path, max_parts: int) -> list[np.ndarray]:
    """Vertex arrays (K, 3) [m] of the convex parts of one piece (see the module docstring)."""
    hull = piece.convex_hull
    if piece.is_watertight and piece.volume > 0 and hull.volume / piece.volume < 1.15:
        return [hull.vertices]  # closed and close to convex
    if not piece.is_watertight and _is_convex(piece):
        return [hull.vertices]  # a convex part whose surface is not closed (seams of a decomposition)
    if not piece.is_watertight:
        warnings.warn(
            f"{path}: an open, non-convex piece (a scan with holes?) is approximated by its convex hull", stacklevel=2
        )
        return [hull.vertices]
    try:
        import coacd
    except ImportError:
        return [hull.vertices]
    try:
        pieces = coacd.run_coacd(coacd.Mesh(piece.vertices, piece.faces), threshold=0.05, max_convex_hull=max_parts)
    except Exception as error:
        raise MeshError(f"{path}: convex decomposition failed ({type(error).__name__}: {error})") from None
    return [np.asarray(vertices) for vertices, _ in pieces]


def _kept(hulls: list[np.ndarray], path: Path, max_parts: int) -> list[np.ndarray]:
    """At most ``max_parts`` of ``hulls``, the largest by volume."""
    if len(hulls) <= max_parts:
        return hulls
    trimesh = _trimesh()
    volumes = [trimesh.convex.convex_hull(h).volume for h in hulls]
    order = np.argsort(volumes)[::-1][:max_parts]
    warnings.warn(f"{path}: {len(hulls)} convex parts, the {max_parts} largest kept", stacklevel=2)
    return [hulls[i] for i in sorted(order)]


def _object_from_hulls(name: str, hulls: list[np.ndarray], path: Path, properties: dict) -> ObjectSpec:
    """An object of convex parts ``hulls`` (vertex arrays [m]), its origin at their centre of volume."""
    trimesh = _trimesh()
    solids = [trimesh.convex.convex_hull(h) for h in hulls]
    volume = sum(s.volume for s in solids)
    extent = float(np.ptp(np.concatenate(hulls), axis=0).max())
    low, high = _PLAUSIBLE_EXTENT
    if not low <= extent <= high or volume <= 0:
        raise MeshError(
            f"{path}: largest extent {extent:.4g} m is implausible for a graspable object ({low}-{high} m); "
            f"is the unit right? (set it in {path.with_suffix('.json').name}, or the URDF's scale)"
        )
    centre = sum(s.volume * s.center_mass for s in solids) / volume
    parts = tuple(Part("mesh", vertices=tuple(tuple(float(c) for c in v - centre) for v in h)) for h in hulls)
    density = float(properties.get("density", 500.0))
    if properties.get("mass") is not None:
        density = float(properties["mass"]) / volume
    return ObjectSpec(name, "mesh", parts, density, float(properties.get("friction", 0.9)), (0.7, 0.7, 0.75, 1.0))


def load_mesh_object(
    path: str | os.PathLike, unit: str = "m", density: float = 500.0, friction: float = 0.9, max_parts: int = 16
) -> ObjectSpec:
    """A mesh file as an object of convex parts (see the module docstring).

    ``max_parts``: most parts CoACD may make of one piece; the object keeps at most 64.
    """
    path = Path(path)
    properties = {"density": density, "friction": friction, **_load_properties(path)}
    unit = properties.pop("unit", unit)
    if unit not in MESH_UNITS:
        raise MeshError(f"{path}: unknown unit {unit!r}; use one of {sorted(MESH_UNITS)}")
    return _object_from_pieces(path.stem, [(path, np.full(3, MESH_UNITS[unit]))], properties, max_parts)


def convex_hulls(path: Path, scale=(1.0, 1.0, 1.0), max_parts: int = 16) -> list[np.ndarray]:
    """Vertex arrays (K, 3) of the convex parts of the mesh file ``path``, scaled by ``scale`` (3,)
    (see the module docstring for how its pieces become parts)."""
    return [hull for piece in _pieces(path, np.asarray(scale, float)) for hull in _convex_parts(piece, path, max_parts)]


def _object_from_pieces(name: str, files: list, properties: dict, max_parts: int) -> ObjectSpec:
    """The object made of the meshes ``files`` ((path, scale (3,)) pairs)."""
    hulls = [hull for path, scale in files for hull in convex_hulls(path, scale, max_parts)]
    if not hulls:
        raise MeshError(f"{files[0][0]}: no piece of the mesh has a volume")
    return _object_from_hulls(name, _kept(hulls, files[0][0], _MAX_PARTS), files[0][0], properties)


def load_urdf_object(path: str | os.PathLike, max_parts: int = 16) -> ObjectSpec:
    """The object a URDF describes: its collision meshes (with their ``scale``), ``mass`` and
    ``lateral_friction``; named after its folder."""
    path = Path(path)
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as error:
        raise MeshError(f"{path}: not a readable URDF ({error})") from None
    files = []
    for mesh in root.iterfind(".//collision/geometry/mesh"):
        scale = np.array([float(v) for v in mesh.get("scale", "1 1 1").split()])
        files.append((path.parent / mesh.get("filename", "").removeprefix("package://"), scale))
    if not files:
        raise MeshError(f"{path}: the URDF has no collision mesh")
    for file, _ in files:
        if not file.is_file():
            raise MeshError(f"{path}: its collision mesh {file.name} is not in {file.parent}")
    properties = {}
    if (mass := root.find(".//inertial/mass")) is not None:
        properties["mass"] = float(mass.get("value"))
    if (friction := root.find(".//contact/lateral_friction")) is not None:
        properties["friction"] = float(friction.get("value"))
    return _object_from_pieces(path.parent.name, files, properties, max_parts)


def load_mesh_folder(folder: str | os.PathLike) -> tuple[ObjectSpec, ...]:
    """Every mesh file of ``folder`` and every sub-folder's URDF object, sorted by name."""
    folder = Path(folder)
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in (".obj", ".stl"))
    urdfs = sorted(u for sub in folder.iterdir() if sub.is_dir() for u in sorted(sub.glob("*.urdf"))[:1])
    if not files and not urdfs:
        raise MeshError(f"{folder}: no .obj or .stl files and no sub-folders with a URDF in this folder")
    return tuple(load_mesh_object(f) for f in files) + tuple(load_urdf_object(u) for u in urdfs)
