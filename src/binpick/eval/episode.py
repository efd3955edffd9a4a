"""Episodes "n out of m" (paper Table I), for any :class:`binpick.cell.Cell`.

A scene starts with m objects in the pick bin.  Grasps are attempted without putting objects back
until n have been removed, or until the attempt cap is reached (default ``max(2 n, n + 10)``: a
policy that keeps failing must not run forever), or until the policy has nothing to propose, or
until the pick bin is empty (cells that can count their objects, like the simulator, offer
``remaining()``).  Objects that fall out of the bin are counted as ``lost``, not hidden; when the
last one leaves, the episode ends ("bin empty") instead of grasping at a bare floor until the cap.
Attempts whose physics went unstable are recorded but count neither as attempts nor as results (the scene was rebuilt).
The clutter protocol common in the grasping literature (e.g. VGN's) also ends a round after a
number of consecutive failures (``max_consecutive_failures``).

The policy is any :data:`binpick.planner.policy.Policy`; the paper's evaluation policy is
:class:`binpick.planner.policy.PlannerPolicy`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Callable

from ..cell import Cell, GraspCommand, GraspOutcome
from ..cell.protocol import reset_cell
from ..errors import ConfigError
from ..planner.policy import Policy

__all__ = ["EpisodeResult", "run_episode", "default_attempt_cap"]


UNSTABLE_IN_A_ROW = 5
"""An episode whose physics went unstable this many attempts in a row ends: unstable attempts count
no attempt, so a scene that is rebuilt unstable every time would otherwise never end."""


def default_attempt_cap(n: int) -> int:
    """The documented cap on attempts for an episode that should remove n objects."""
    return max(2 * n, n + 10)


@dataclass
class EpisodeResult:
    """One episode's numbers; ``rows`` has one dictionary per attempt."""

    seed: int
    target: int
    objects: int
    successes: int = 0
    attempts: int = 0
    unstable: int = 0
    lost: int = 0
    """Objects that fell out of the pick bin, while dropping and while picking."""
    lost_dropping: int = 0
    """Of ``lost``, those that fell out while the scene was dropped (before the first attempt)."""
    not_dropped: int = 0
    """Objects of the scenario that were not dropped: they did not fit the bin."""
    double_picks: int = 0
    """Attempts that carried more than one object out of the bin (a failure unless the cell says otherwise)."""
    stopped_because: str = ""
    rows: list = field(default_factory=list)

    @property
    def grasp_rate(self) -> float:
        return self.successes / self.attempts if self.attempts else float("nan")

    @property
    def declutter_rate(self) -> float:
        """Share of the scene's objects removed by grasps."""
        return self.successes / self.objects if self.objects else float("nan")

    def to_dict(self) -> dict:
        return {**asdict(self), "grasp_rate": self.grasp_rate, "declutter_rate": self.declutter_rate}


def _stop_reason(
    result: EpisodeResult, cell: Cell, cap: int, failures_in_a_row: int, max_consecutive_failures: int | None
) -> str | None:
    """Why the episode ends before its next attempt, or None to go on."""
    if result.successes >= result.target:
        return "target reached"
    if result.attempts >= cap:
        return "attempt cap"
    if max_consecutive_failures is not None and failures_in_a_row >= max_consecutive_failures:
        return f"{failures_in_a_row} failures in a row"
    remaining = getattr(cell, "remaining", None)
    if callable(remaining) and remaining() == 0:
        return "bin empty"
    return None


def _attempt_row(command: GraspCommand, outcome: GraspOutcome) -> dict:
    """What an episode records of one attempt."""
    return {
        "reward": outcome.reward,
        "final_width": outcome.final_width,
        "object": outcome.object_id,
        "collisions": list(outcome.collisions),
        "unstable": outcome.unstable,
        "objects_lifted": outcome.objects_lifted,
        "primitive": command.primitive,
        "duration_s": outcome.duration,
    }


def run_episode(
    cell: Cell,
    policy: Policy,
    n: int,
    m: int,
    seed: int,
    max_attempts: int | None = None,
    on_attempt: Callable[[EpisodeResult, GraspOutcome], None] | None = None,
    max_consecutive_failures: int | None = None,
) -> EpisodeResult:
    """Run one "n out of m" episode on ``cell`` (reset with ``seed`` and ``m`` objects)."""
    if not 0 < n <= m:
        raise ConfigError(f"need 0 < n <= m, got n={n}, m={m}")
    cap = default_attempt_cap(n) if max_attempts is None else max_attempts
    present = reset_cell(cell, seed, m)
    result = EpisodeResult(seed, n, m if present is None else present)
    history: list = []
    failures_in_a_row = unstable_in_a_row = 0
    while (reason := _stop_reason(result, cell, cap, failures_in_a_row, max_consecutive_failures)) is None:
        if unstable_in_a_row >= UNSTABLE_IN_A_ROW:
            reason = f"physics unstable {unstable_in_a_row} times in a row"
            break
        frame = cell.observe()
        command = policy(frame, history)
        if command is None:
            reason = "no grasp proposed"
            break
        outcome = cell.execute(command)
        history.append((command, outcome))
        unstable_in_a_row = unstable_in_a_row + 1 if outcome.unstable else 0
        if outcome.unstable:
            result.unstable += 1
        else:
            result.attempts += 1
            result.successes += outcome.reward
            result.double_picks += int(outcome.double_pick)
            failures_in_a_row = 0 if outcome.reward else failures_in_a_row + 1
        result.rows.append(_attempt_row(command, outcome))
        if on_attempt is not None:
            on_attempt(result, outcome)
    result.stopped_because = reason
    state = getattr(cell, "state", None)
    result.lost = getattr(state, "lost", 0)
    result.lost_dropping = getattr(state, "lost_dropping", 0)
    result.not_dropped = getattr(state, "not_dropped", 0)
    return result
