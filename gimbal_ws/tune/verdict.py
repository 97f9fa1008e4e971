"""What a tuning hands back: the best feasible trial when it beats the starting values (the
scenario's own parameters), else the starting values when they are feasible, else nothing; and
the one line that says which, on screen, in report.md and in best.yaml's header."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from gimbal_ws.tune.evaluate import TrialResult
from gimbal_ws.tune.search import RESULT, SLOT, best, is_start_trial


@dataclass
class Verdict:
    direction: str  # minimize | maximize
    best: Any | None  # the best feasible trial (Optuna's FrozenTrial), or None
    start: TrialResult  # the starting values' result

    @property
    def best_result(self) -> dict[str, Any] | None:
        return None if self.best is None else self.best.user_attrs[RESULT]

    @property
    def keeps_start(self) -> bool:
        """No feasible trial beats the feasible starting values: they are what the tuning hands back."""
        if not self.start.feasible or math.isnan(self.start.objective):
            return False
        if self.best is None:
            return True
        value, start = self.best_result["objective"], self.start.objective
        return not (value < start if self.direction == "minimize" else value > start)

    @property
    def params(self) -> dict[str, Any] | None:
        """The parameters handed back (best.yaml's), or None: nothing feasible is known."""
        if self.keeps_start:
            return dict(self.start.params)
        return None if self.best is None else dict(self.best_result["params"])

    @property
    def objective(self) -> float | None:
        """The objective of what is handed back."""
        if self.keeps_start:
            return self.start.objective
        return None if self.best is None else self.best_result["objective"]

    def finding(self) -> str:
        """What the trials gave against the starting values."""
        start = f"{self.start.objective:.5g}"
        if self.keeps_start:
            if self.best is None:
                return f"no feasible trial; the starting values are feasible (objective {start})"
            if is_start_trial(self.best, self.start.params):
                return f"no trial beat the starting values (trial 0, objective {start})"
            return (f"no trial beat the starting values (objective {start}; the best feasible trial, "
                    f"{self.best.user_attrs[SLOT]}, gives {self.best_result['objective']:.5g})")  # fmt: skip
        if self.best is None:
            return "no feasible trial, and the starting values are infeasible too"
        against = f"starting values {start}" if self.start.feasible else "the starting values are infeasible"
        value = self.best_result["objective"]
        return f"best: trial {self.best.user_attrs[SLOT]}, objective {value:.5g} ({against})"

    def line(self) -> str:
        """One line: the finding and what best.yaml holds."""
        if self.keeps_start:
            return f"{self.finding()}: best.yaml holds the starting values"
        return self.finding() + (": no best.yaml" if self.best is None else "")


def verdict(direction: str, trials: list[Any], start: TrialResult) -> Verdict:
    return Verdict(direction, best(trials, direction), start)
