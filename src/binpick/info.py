"""What this installation can do: package versions, rendering backends, compute devices.

Used by ``binpick info``.  Nothing here imports the simulator or torch unless asked to probe
devices, and every probe that fails is reported, never raised.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools
import importlib.metadata
import importlib.util
import os
import platform
import subprocess
import sys
from pathlib import Path

__all__ = ["collect_info", "package_versions", "provenance", "machine"]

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


@functools.lru_cache(maxsize=1)
def provenance() -> dict:
    """Which code made a result: ``{"version", "commit", "dirty"}``.

    ``commit`` is the git commit of the source checkout this package runs from and ``dirty``
    whether its tracked files differ from that commit; both None where the package is not run from
    a checkout (an installed wheel) or git cannot tell.  Written into every results JSON, model card
    and ``binpick info``.  Asked once per process (cached): commands that write results ask when
    they start, so a commit made while they run is not taken for the code they run.
    """
    from . import __version__

    package = Path(__file__).resolve().parent
    commit = _git(package, "rev-parse", "HEAD")
    top = _git(package, "rev-parse", "--show-toplevel")
    if commit is None or top is None or Path(top).resolve() / "src" / "binpick" != package:
        return {"version": __version__, "commit": None, "dirty": None}
    status = _git(package, "status", "--porcelain", "--untracked-files=no")
    return {"version": __version__, "commit": commit, "dirty": None if status is None else bool(status)}


def _git(folder: Path, *args: str) -> str | None:
    """``git -C folder args`` stripped, or None where git is missing or fails."""
    try:
        done = subprocess.run(["git", "-C", str(folder), *args], capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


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


def machine() -> dict:
    """The CPU this runs on: its model name (from /proc/cpuinfo, else the platform's word), the cores
    this process may use and the machine's; timings name it, since machines of one kind differ."""
    import platform

    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:  # not Linux
        pass
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return {"cpu": model, "cores": usable, "machine_cores": os.cpu_count()}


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
    """A JSON-able report: ``binpick`` (:func:`provenance`), ``python``, ``platform``, ``packages``,
    ``rendering``, ``devices``."""
    return {
        "binpick": provenance(),
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "packages": package_versions(),
        "rendering": _rendering_backends(),
        "devices": _devices(probe_torch),
    }
