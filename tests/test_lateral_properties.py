"""Properties of the controller C_bc that must hold for every surface (hypothesis draws the surfaces),
and the pure-Python kernels against the compiled ones they define."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from binpick import jit
from binpick.gripper import Gripper
from binpick.lateral import LateralConfig, LateralController, kernels, vectorised
from binpick.ortho import OrthoImage, OrthoSpec

P = 320.0  # px/m
SPEC = OrthoSpec((0.5, 0.5), P, (-0.05, 0.5))  # 160 x 160 cells; (0, 0) is a cell corner
ROWS, COLS = SPEC.shape
X, Y = SPEC.pixel_to_plane(*np.meshgrid(np.arange(ROWS), np.arange(COLS), indexing="ij"))
CFG = LateralConfig(min_grasp_depth=0.0, min_held_height=0.0)  # planes and bumps: nothing between the jaws
CONTROLLER = LateralController(Gripper(), CFG)
PROPERTY = settings(max_examples=30, deadline=None, derandomize=True)
"""Derandomized: the same examples on every run, so a failure is reproducible from the log."""

angles = st.floats(-0.45, 0.45)
yaws = st.floats(-math.pi, math.pi)
primitives = st.integers(0, 3)


def image(height) -> OrthoImage:
    return OrthoImage(np.asarray(height, dtype=np.float32), SPEC)


def bumps(seed: int) -> np.ndarray:
    """(ROWS, COLS) heights [m]: six Gaussian bumps of 1-4 cm on the floor, drawn from ``seed``."""
    rng = np.random.default_rng(seed)
    return sum(
        rng.uniform(0.01, 0.04) * np.exp(-((X - cx) ** 2 + (Y - cy) ** 2) / (2 * s**2))
        for cx, cy, s in rng.uniform([-0.06, -0.06, 0.008], [0.06, 0.06, 0.03], (6, 3))
    )


@PROPERTY
@given(theta=angles, phi=angles, a=yaws, primitive=primitives)
def test_a_tilted_plane_gives_its_tilt(theta, phi, a, primitive):
    # Height rises along y_grasp with tan(theta) and falls along x_grasp with tan(phi).
    x_grasp, y_grasp = math.cos(a) * X + math.sin(a) * Y, -math.sin(a) * X + math.cos(a) * Y
    height = 0.1 + math.tan(theta) * y_grasp - math.tan(phi) * x_grasp
    result = CONTROLLER.adapt(image(height), 0.0, 0.0, a, primitive)
    assert math.isclose(result.beta, theta, abs_tol=1e-4)
    assert math.isclose(result.gamma, phi, abs_tol=1e-4)


@PROPERTY
@given(seed=st.integers(0, 2**31 - 1), primitive=primitives)
def test_a_mirrored_window_gives_the_mirrored_angle(seed, primitive):
    height = bumps(seed)
    base = CONTROLLER.adapt(image(height), 0.0, 0.0, 0.0, primitive)
    flip_y = CONTROLLER.adapt(image(height[::-1, :]), 0.0, 0.0, 0.0, primitive)  # rows: y -> -y
    flip_x = CONTROLLER.adapt(image(height[:, ::-1]), 0.0, 0.0, 0.0, primitive)  # columns: x -> -x
    assert math.isclose(flip_y.beta, -base.beta, abs_tol=1e-9)
    assert math.isclose(flip_y.gamma, base.gamma, abs_tol=1e-7)  # heights are float32
    assert math.isclose(flip_x.gamma, -base.gamma, abs_tol=1e-9)
    assert math.isclose(flip_x.beta, base.beta, abs_tol=1e-7)
    np.testing.assert_allclose(flip_y.b_interval, (-base.b_interval[1], -base.b_interval[0]), atol=1e-9)
    np.testing.assert_allclose(flip_x.c_interval, (-base.c_interval[1], -base.c_interval[0]), atol=1e-9)


@PROPERTY
@given(seed=st.integers(0, 2**31 - 1), a=yaws, noise=st.floats(1e-6, 2e-5))
def test_small_noise_gives_a_small_change(seed, a, noise):
    height = 0.03 + 0.02 * np.sin(25 * X) * np.cos(18 * Y)
    reference = CONTROLLER.adapt(image(height), 0.003, -0.002, a, 1)
    noisy = height + np.random.default_rng(seed).normal(0.0, noise, height.shape)
    result = CONTROLLER.adapt(image(noisy), 0.003, -0.002, a, 1)
    assert abs(result.beta - reference.beta) < 100 * noise + 1e-3
    assert abs(result.gamma - reference.gamma) < 100 * noise + 1e-3


COMPILED = (
    "_point_contact",
    "_contact",
    "_contacts",
    "_section_tops",
    "_section_angles",
    "_section_limits",
    "_centre_and_pads",
    "_slope_across",
    "_strip_slopes",
    "_window_statistics",
)
"""The compiled kernels; each has a pure-Python definition ``NAME_py``."""
NUMPY_VERSIONS = {
    "_centre_and_pads": vectorised.centre_and_pads,
    "_slope_across": vectorised.slope_across,
    "_strip_slopes": vectorised.strip_slopes,
    "_section_tops": vectorised.section_tops,
}
"""The kernels with a vectorised NumPy version (:mod:`binpick.lateral.vectorised`)."""


def kernel_outputs(seed: int) -> list:
    """What the kernels compute on random inputs drawn from ``seed``: window statistics, contact
    angles of 50 cells, and one section's limits (missing pixels included)."""
    rng = np.random.default_rng(seed)
    window = np.asarray(bumps(seed)[40:73, 40:73], dtype=np.float64)
    window[rng.random(window.shape) < 0.2] = np.nan
    statistics = kernels._window_statistics(window, 1 / P, 0.004, 0.0275, 0.0375, 0.01, 0.03, 0.02, 0.0375, 0.035)
    x_near = rng.uniform(0.0, 0.1, 50)
    contacts = np.empty(50)
    kernels._contacts(
        x_near, x_near + rng.uniform(0.001, 0.02, 50), rng.uniform(-0.02, 0.12, 50), 0.0, 0.06, 0.02, contacts
    )
    limits = kernels._section_limits(
        np.ascontiguousarray(window[:, :25]),
        1 / P,
        0.01,
        0.1,
        True,
        0.05,
        0.03,
        0.006,
        0.012,
        0.0125,
        0.06,
        0.12,
        0.012,
        0.025,
    )
    return [np.asarray(statistics), contacts, np.asarray(limits)]


@pytest.mark.skipif(not jit.available(), reason="numba is not installed: only the Python kernels exist")
@pytest.mark.parametrize("seed", range(6))
def test_python_kernels_equal_the_compiled_ones(seed, monkeypatch):
    compiled = kernel_outputs(seed)  # first, so that numba compiles against the compiled globals
    for name in COMPILED:  # the fallback where numba is missing: every kernel its Python definition
        monkeypatch.setattr(kernels, name, getattr(kernels, name + "_py"))
    python = kernel_outputs(seed)
    for ours, theirs in zip(python, compiled, strict=True):
        np.testing.assert_allclose(ours, theirs, rtol=1e-12, atol=0)  # libm and LLVM may differ in the last bit
    for name, numpy_version in NUMPY_VERSIONS.items():  # what binpick plan runs: bit-identical to the loops
        monkeypatch.setattr(kernels, name, numpy_version)
    for ours, theirs in zip(kernel_outputs(seed), python, strict=True):
        np.testing.assert_array_equal(ours, theirs)
    assert np.isfinite(compiled[1]).any() and np.isfinite(compiled[2]).all()  # the draws reach real contacts
