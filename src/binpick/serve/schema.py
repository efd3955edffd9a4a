"""Request and response bodies of the planning service: the contract its OpenAPI schema shows.

Images travel as base64 of the bytes of the file they would be on disk (``format`` is the file
type: ``png``/``tiff``/``npy``/``npz`` for depth, ``png``/``jpg`` for colour), so a request holds
exactly what ``binpick plan`` would read.  Lengths are metres, angles radians, as everywhere.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

__all__ = ["EncodedImage", "PlanRequest", "OutcomeRequest", "OutcomeResponse", "PlanResponse", "ErrorResponse"]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class EncodedImage(_Strict):
    """An image file's bytes, base64-encoded."""

    format: Literal["png", "tif", "tiff", "npy", "npz", "jpg", "jpeg"]
    data: str = Field(description="base64 of the file's bytes")


class PlanRequest(_Strict):
    """The inputs of ``binpick plan``, as JSON."""

    depth: EncodedImage
    depth_unit: str | float = Field(description="m, mm, 0.1mm, um, or metres per count")
    intrinsics: dict[str, Any] = Field(description="width, height, fx, fy, cx, cy [px] (or K and width, height)")
    color: EncodedImage | None = None
    pose: list[list[float]] | None = Field(None, description="T_world_cam, 4 x 4; default: world = camera")
    base_pose: list[list[float]] | None = Field(
        None, description="T_base_world, 4 x 4: each grasp also carries `robot` (base-frame pose, waypoints, gripper)"
    )
    bin: dict[str, Any] | None = Field(None, description="binpick.workspace.Bin fields; default: the default bin")
    gripper: dict[str, Any] | str | None = Field(
        None, description="binpick.gripper.Gripper fields or a preset name (franka-hand, ...); default gripper"
    )
    mode: Literal["6dof", "planar"] = "6dof"
    lateral: Literal["model-based", "learned"] = Field(
        "model-based", description="b and c from the controller, or from a learned-lateral model's variants"
    )
    grasps: int = Field(5, ge=1, le=50, description="how many ranked grasps to return")
    fallback: bool = Field(
        False, description="when nothing passes every check, return too-shallow grasps marked relaxed"
    )
    session: str | None = Field(
        None,
        max_length=128,
        description="a cell's id: its reported failures are avoided in its next plans; a session belongs to "
        "the client address that opened it and lives until the server restarts",
    )


class PlanResponse(BaseModel):
    """What ``binpick plan --json`` prints, plus the session."""

    grasps: list[dict[str, Any]]
    rejections: dict[str, int]
    timing_ms: dict[str, float]
    warnings: list[str] = Field(
        default_factory=list,
        description="what was mended in the frame, and what of the gripper, bin and camera lies outside the "
        "model's training (or that its card records no training ranges)",
    )
    coverage_checked: list[str] = Field(
        default_factory=list, description="what was checked against the model's training ranges (empty: nothing)"
    )
    model: str
    mode: str
    gripper: dict[str, Any]
    bin: dict[str, Any]
    planner: dict[str, Any]
    session: str | None = None


class OutcomeRequest(_Strict):
    """How a grasp of the session's last plan went."""

    session: str = Field(max_length=128)
    rank: int = Field(0, ge=0, description="which grasp of the last plan was executed")
    success: bool


class OutcomeResponse(BaseModel):
    session: str
    failures_since_success: int
    """Failed grasps the session's next plans stay away from (at most the policy's memory)."""


class ErrorResponse(BaseModel):
    detail: str
    """One line: what was wrong and what to check (the CLI's message)."""
