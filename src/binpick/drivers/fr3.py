"""The Franka arm's and hand's geometry that the driver and the reach check share (FR3 and Panda)."""

from __future__ import annotations

import numpy as np

__all__ = ["SHOULDER", "REACH", "FLANGE_TO_TCP", "R_GRASP_TCP"]

SHOULDER = np.array([0.0, 0.0, 0.333])
"""The arm's second joint axis above its base [m]."""
REACH = 0.855
"""The flange's largest distance from the shoulder [m] (the datasheets' reach)."""
FLANGE_TO_TCP = 0.1034
"""The Franka Hand's TCP beyond the flange, along the approach [m]."""
R_GRASP_TCP = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
"""(3, 3) the Franka TCP's axes in the grasp frame: z along the approach (-z_grasp), y along the jaws (x_grasp)."""
