"""What this installation can do: package versions, rendering backends, compute devices.

Used by ``binpick info``.  Nothing here imports the simulator or torch unless asked to probe
devices, and every probe that fails is reported, never raised.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import importlib.metadata
import importlib.util
import os
import platform
import sys

__all__ = ["collect_info", "package_versions"]

_PACKAGES = ("binpick", "numpy", "numba", "opencv-python-headless", "mujoco", "torch", "safetensors", "onnxruntime")


def _version(distribution: str) -> str | None:
    try:
        return importlib.metadata.version(distribution)
    except importlib.metadata.PackageNotFoundError:
        return None


def package_versions() -> dict[str, str | None]:
    """Installed versions of the packages behind every number (None: not installed).

    Written into every benchmark result: the simulation is chaotic, so another MuJoCo, NumPy or
    ONNX Runtime build changes the outcome of individual grasps, and a row's rate by a few points.
    """
    return {name: _version(name) for name in _PACKAGES}


def _importable(module: str) -> bool:
    """True if ``module`` can be found (a finder that raises counts as not installed)."""
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def _shared_library(*names: str) -> str | None:
    for name in names:
        try:
            ctypes.CDLL(name)
            return name
        except OSError:
            found = ctypes.util.find_library(name.removeprefix("lib").split(".so")[0])
            if found:
                try:
                    ctypes.CDLL(found)
                    return found
                except OSError:
                    pass
    return None


def _rendering_backends() -> dict[str, dict]:
    has_mujoco = _importable("mujoco")
    egl = _shared_library("libEGL.so.1", "libEGL.so")
    osmesa = _shared_library("libOSMesa.so.8", "libOSMesa.so.6", "libOSMesa.so")
    return {
        "egl": {"available": bool(has_mujoco and egl), "library": egl},
        "osmesa": {"available": bool(has_mujoco and osmesa), "library": osmesa},
        # mj_multiRay needs no OpenGL at all: the fallback that always works with MuJoCo.
        "raycast": {"available": has_mujoco, "library": None},
        "selected": os.environ.get("MUJOCO_GL"),
    }


def _devices(probe_torch: bool) -> dict:
    devices: dict = {"cpu_count": os.cpu_count(), "torch": None, "onnxruntime": None}
    if probe_torch and _importable("torch"):
        try:
            import torch

            devices["torch"] = {
                "cuda_available": bool(torch.cuda.is_available()),
                "cuda_devices": [torch.cuda.get_device_name(i) for i in range(torch.cuda.device_count())],
                "threads": torch.get_num_threads(),
            }
        except Exception as error:  # a broken install must not break `binpick info`
            devices["torch"] = {"error": f"{type(error).__name__}: {error}"}
    if _importable("onnxruntime"):
        try:
            import onnxruntime

            devices["onnxruntime"] = {"providers": onnxruntime.get_available_providers()}
        except Exception as error:
            devices["onnxruntime"] = {"error": f"{type(error).__name__}: {error}"}
    return devices


def collect_info(probe_torch: bool = True) -> dict:
    """A JSON-able report: ``python``, ``platform``, ``packages``, ``rendering``, ``devices``."""
    return {
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "packages": package_versions(),
        "rendering": _rendering_backends(),
        "devices": _devices(probe_torch),
    }
