"""The exploration schedule and the curriculum (paper III-E, IV-A), every number a setting.

Attempts 0 .. ``random_attempts``: uniformly random grasps (paper: 4,000).  Then Boltzmann
sampling with a temperature lowered geometrically from ``temperature_start`` to ``temperature_end``
until ``boltzmann_until`` (paper: 18,000), then epsilon-greedy (paper: epsilon = 0.1).  The network
is retrained every ``retrain_every`` attempts (paper: 200).  The curriculum raises the number of
objects per scene with the attempt count: (attempts, objects) steps, starting from single objects.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import ConfigError

__all__ = ["Schedule"]


@dataclass(frozen=True)
class Schedule:
    random_attempts: int = 4000
    boltzmann_until: int = 18000
    temperature_start: float = 0.3
    temperature_end: float = 0.02
    epsilon: float = 0.1
    retrain_every: int = 200
    curriculum: tuple[tuple[int, int], ...] = ((0, 1), (2000, 5), (6000, 10), (12000, 20))

    def __post_init__(self) -> None:
        if not 0 <= self.random_attempts <= self.boltzmann_until:
            raise ConfigError("need 0 <= random_attempts <= boltzmann_until")
        if not 0 < self.temperature_end <= self.temperature_start:
            raise ConfigError("need 0 < temperature_end <= temperature_start")
        if not self.curriculum or self.curriculum[0][0] != 0:
            raise ConfigError("the curriculum must start at attempt 0")
        if list(self.curriculum) != sorted(self.curriculum):
            raise ConfigError("curriculum steps must be sorted by attempt")
        object.__setattr__(self, "curriculum", tuple(tuple(int(v) for v in step) for step in self.curriculum))

    def phase(self, attempt: int) -> str:
        """``random``, ``boltzmann`` or ``epsilon_greedy`` at this attempt count."""
        if attempt < self.random_attempts:
            return "random"
        if attempt < self.boltzmann_until:
            return "boltzmann"
        return "epsilon_greedy"

    def temperature(self, attempt: int) -> float:
        """Boltzmann temperature: geometric from start to end over the Boltzmann phase."""
        span = max(self.boltzmann_until - self.random_attempts, 1)
        progress = min(max((attempt - self.random_attempts) / span, 0.0), 1.0)
        return self.temperature_start * math.exp(progress * math.log(self.temperature_end / self.temperature_start))

    def selection(self, attempt: int) -> tuple[str, dict]:
        """(selection method of :mod:`binpick.model.selection`, its parameters) at this attempt."""
        phase = self.phase(attempt)
        if phase == "random":
            return "uniform", {}
        if phase == "boltzmann":
            return "boltzmann", {"temperature": self.temperature(attempt)}
        return "epsilon_greedy", {"epsilon": self.epsilon}

    def objects(self, attempt: int) -> int:
        """Objects per scene at this attempt (the curriculum)."""
        count = self.curriculum[0][1]
        for start, objects in self.curriculum:
            if attempt >= start:
                count = objects
        return count

    def retrain_due(self, attempt: int) -> bool:
        return attempt > 0 and attempt % self.retrain_every == 0
