"""The model-based lateral controller C_bc (paper Sec. III-C): height z, angles b and c, checks.

:class:`LateralController` adapts one planar grasp; :class:`LateralConfig` holds every constant;
:class:`Adaptation` is its result and :class:`Rejection` the reasons it can give.  The derivation
is in ``docs/controller.md``.
"""

from ..lazy_exports import lazy_exports
from .config import LEARNED_VARIANTS, Adaptation, ControllerMode, LateralConfig, LateralVariant, Rejection

__getattr__, __dir__ = lazy_exports(
    __name__, {"LateralController": "controller", "first_contact_angle": "kernels"}
)  # the controller imports numba and OpenCV; the configuration alone does not

__all__ = [
    "LateralConfig",
    "LateralController",
    "LateralVariant",
    "LEARNED_VARIANTS",
    "Adaptation",
    "Rejection",
    "ControllerMode",
    "first_contact_angle",
]
