"""The solver record of an MPC run: step times, OSQP iterations, failures and fallbacks,
relaxed bounds — the run's part of :meth:`controllers.mpc.MPC.stats` (a result's
``solver``)."""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

FALLBACKS = ("previous_plan", "lqr", "hold")
"""What a failed step applies, in the order tried (thesis-notes §12.1)."""


class SolverRecord:
    """Counts and times of the steps of one run (``MPC.reset`` starts a new record).

    Parameters
    ----------
    bounded_names : sequence of str
        The states with bound rows, in the QP's order (the keys of ``soft_violation``).

    Attributes
    ----------
    softened : int
        Solves that stayed feasible only with the hard state bounds softened.
    inaccurate : int
        Usable solves that ended "solved inaccurate".
    fallbacks : dict
        :data:`FALLBACKS` entry → how often it was applied.
    """

    def __init__(self, bounded_names: Sequence[str]) -> None:
        self.bounded_names = tuple(bounded_names)
        self.t_model: list[float] = []
        self.t_update: list[float] = []
        self.t_solve: list[float] = []
        self.t_step: list[float] = []
        self.iterations: list[int] = []
        self.qps: list[int] = []
        self.failures = 0
        self.reasons: dict[str, int] = {}
        self.fallbacks = dict.fromkeys(FALLBACKS, 0)
        self.softened = 0
        self.inaccurate = 0
        self.violation = np.zeros(len(self.bounded_names))

    def step(self, *, model: float, update: float, solve: float, total: float,
             iterations: int, qps: int | None = None) -> None:
        """One step's times (s): re-linearize and discretize, write the QP data, OSQP's
        solve, the whole step; its OSQP iterations, and its QPs (iterative modes only)."""
        self.t_model.append(model)
        self.t_update.append(update)
        self.t_solve.append(solve)
        self.t_step.append(total)
        self.iterations.append(iterations)
        if qps is not None:
            self.qps.append(qps)

    def failed(self, reason: str) -> None:
        """A step without a usable solve; ``reason``: OSQP's status or what else failed."""
        self.failures += 1
        self.reasons[reason] = self.reasons.get(reason, 0) + 1

    def relaxed(self, slack: np.ndarray) -> None:
        """The bound relaxation (b,) of an accepted plan, SI of each bounded state."""
        self.violation = np.maximum(self.violation, slack)

    def stats(self) -> dict[str, Any]:
        """``steps`` … ``soft_violation`` of :meth:`controllers.mpc.MPC.stats` (times in ms)."""
        def ms(values: list[float], q: float) -> float | None:
            return float(np.percentile(values, q) * 1e3) if values else None

        def median(values: list[int]) -> float | None:
            return float(np.median(values)) if values else None

        def most(values: list[int]) -> int | None:
            return int(max(values)) if values else None

        return {
            "steps": len(self.t_step),
            "solve_ms_median": ms(self.t_solve, 50),
            "solve_ms_p99": ms(self.t_solve, 99),
            "solve_ms_max": ms(self.t_solve, 100),
            "step_ms_median": ms(self.t_step, 50),
            "step_ms_p99": ms(self.t_step, 99),
            "step_ms_max": ms(self.t_step, 100),
            "model_ms_median": ms(self.t_model, 50),
            "update_ms_median": ms(self.t_update, 50),
            "iterations_median": median(self.iterations),
            "iterations_max": most(self.iterations),
            "sqp_iterations_median": median(self.qps),
            "sqp_iterations_max": most(self.qps),
            "failures": self.failures,
            "failure_reasons": dict(self.reasons),
            "fallbacks": dict(self.fallbacks),
            "softened": self.softened,
            "inaccurate": self.inaccurate,
            "soft_violation_max": float(self.violation.max()) if self.violation.size else 0.0,
            "soft_violation": {name: float(v)
                               for name, v in zip(self.bounded_names, self.violation)},
        }
