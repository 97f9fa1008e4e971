"""A node's way through the steps of a lockstep run when its steps follow its inputs (the gyro on
the plant's LOS rate, the controller on its joined inputs, the base motion on /clock): which step
is next, the /diagnostics of each step, the end of a bounded run, and, if the node stops before
that, what its step lacked."""

from __future__ import annotations

from collections.abc import Callable

from gimbal_common.ros.lockstep.stall import report_incomplete


class StepFollower:
    """``k``: the node's next step. ``begin(k)`` as step k's work starts (its /diagnostics, every
    DIAG_PERIOD_S of simulation time); ``end(k)`` once it is done (the node's run is done after
    step ``last``: n_steps - 1, or n_steps for a node that publishes one step more). ``finish()``
    at stop: a run stopped short logs the step it was at and ``lacking(k)``, what that step lacked."""

    def __init__(self, node, n_steps: int, lacking: Callable[[int], list[str]], extra_steps: int = 0) -> None:
        self.node = node
        self.n_steps = n_steps
        self.last = n_steps - 1 + extra_steps
        self.lacking = lacking
        self.k = 0
        self.begin: Callable[[int], None] = node.diagnostics_tick  # begin(k): the node's, one call less

    def end(self, k: int) -> None:
        self.k = k + 1
        if self.n_steps and k == self.last:
            self.node.run_done()

    def finish(self) -> None:
        node = self.node
        if node.run_started and self.n_steps and self.k < self.n_steps:
            report_incomplete(node, self.k, self.n_steps, self.lacking(self.k), node.dt_ns)
