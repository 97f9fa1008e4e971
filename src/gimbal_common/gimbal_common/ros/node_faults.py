"""The faults a node applies (a mixin of GimbalNode): the fault row of its step and what its
/diagnostics says while they are active (gimbal_common.faults)."""

from __future__ import annotations

from gimbal_common import faults as faults_mod
from gimbal_common.ros.diagnostics import Status
from gimbal_common.timebase import NS_PER_S, step_time


class NodeFaults:
    """GimbalNode's faults: ``faults`` and ``fault_role`` are set by
    ``runtime_parameters.declare_faults``."""

    def fault_row_at(self, k: int) -> tuple[float, ...]:
        """The fault row of step k (gimbal_common.faults) of the node's ``faults``. When the set of
        active faults this node applies changes, /diagnostics goes out (``diagnostics_event``: in
        lockstep at once, stamped t_k; in realtime after the step), so a window shorter than the
        diagnostics period is still reported, and its end too."""
        dt = self._diag_dt_ns / NS_PER_S
        row = faults_mod.fault_row(self.faults, k, dt)
        active = faults_mod.applied_active(self.faults, self.fault_role, step_time(k, dt))
        if active != self._faults_active:  # faults.diagnostics_events counts these for the runner
            self._faults_active = active
            self.diagnostics_event(k * self._diag_dt_ns)
        return row

    def fault_status(self, level: str, text: str, values: dict[str, object]) -> Status:
        """While faults this node applies are active: WARN naming them (after what the status
        already warns of), and per fault ``fault.<kind>``: its window
        (gimbal_common.faults.Fault.describe); otherwise as given."""
        if not self._faults_active:
            return level, text, values
        values = {**values, **{f"fault.{f.kind}": f.describe() for f in self._faults_active}}
        said = f"fault active: {', '.join(f.kind for f in self._faults_active)}"
        if level == "OK":
            return "WARN", said, values
        return level, f"{text}; {said}", values
