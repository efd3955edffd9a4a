"""Planes in the camera's frame: the least-squares refit to the points near one (or over a rectangle
of it), and its in-plane axes.

A plane is (n, d) with n . p + d = 0, n (3,) a unit normal pointing at the camera, points (N, 3)
float64 [m] in the camera's optical frame.
"""

from __future__ import annotations

import numpy as np

__all__ = ["INLIER", "refit", "refit_inside", "plane_axes"]

INLIER = 0.005
"""[m] points this close to a plane are on it (RANSAC and the final refit)."""


def refit(points: np.ndarray, normal: np.ndarray, offset: float, inlier: float = INLIER) -> tuple[np.ndarray, float]:
    """The least-squares plane through the points within ``inlier`` [m] of (normal, offset)."""
    inliers = points[np.abs(points @ normal + offset) < inlier]
    centre = inliers.mean(axis=0)
    refined = np.linalg.svd(inliers - centre, full_matrices=False)[2][-1]
    refined = refined if refined @ normal > 0 else -refined
    return refined, -float(refined @ centre)


def refit_inside(
    points: np.ndarray, normal: np.ndarray, offset: float, rectangle, margin: float, band: float, min_points: int = 500
) -> tuple[np.ndarray, float] | None:
    """The plane refitted to the points within ``band`` [m] of (normal, offset) that lie over
    ``rectangle`` ((centre u, v), (side, side), angle [deg] in :func:`plane_axes`' u, v) shrunk by
    ``margin`` [m], then to those within :data:`INLIER` of that; None with fewer than ``min_points``."""
    (cu, cv), (side_a, side_b), angle = rectangle
    theta = np.deg2rad(angle)
    u, v = (points @ plane_axes(normal)[:, :2] - np.array([cu, cv])).T
    along, across = u * np.cos(theta) + v * np.sin(theta), -u * np.sin(theta) + v * np.cos(theta)
    inside = (np.abs(along) < 0.5 * side_a - margin) & (np.abs(across) < 0.5 * side_b - margin)
    near = inside & (np.abs(points @ normal + offset) < band)
    if near.sum() < min_points:
        return None
    normal, offset = refit(points[near], normal, offset, inlier=band)
    return refit(points[near], normal, offset)


def plane_axes(normal: np.ndarray) -> np.ndarray:
    """(3, 3) columns u, v, n: u the camera's x axis projected onto the plane, v = n x u."""
    u = np.array([1.0, 0.0, 0.0]) - normal[0] * normal
    u /= np.linalg.norm(u)
    return np.column_stack([u, np.cross(normal, u), normal])
