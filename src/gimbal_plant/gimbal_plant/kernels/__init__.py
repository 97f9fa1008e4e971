"""The plant's arithmetic as plain functions of floats: the one home of the plant's physics and of
its step's control flow, by job:

  layout        the state, parameter, torque-row and output layouts (X_*, P_*, U_*, O_*)
  limits        the drive's voltage clip and current foldback, the hard stops, the limit counts
  torques       friction, static unbalance (eq 15), cable restraint, disturbance torques, the
                joints' net torques
  faults        the plant's faults at the drive and the stuck rotor's clamp
  rigid_body    the rigid-body joint accelerations
  etdrk4        one ETDRK4 substep and its nonlinear remainder
  step          the control step (the substeps of one period) and the outputs of an instant
  structure     the two-inertia plant of an axis with its structural mode on, and its RK4 substep
  coefficients  ETDRK4's coefficients per (substep, elevation grid point)

GimbalPlant (and so the plant node) calls these in the interpreter; the in-process engine's loop
(gimbal_ws.engine.steploop) calls the very same functions, interpreted or compiled by numba
(gimbal_ws.engine.jit), so both execute the same operations in the same order. Rules for these
modules: scalars and indexable float containers (tuples or lists in the interpreter; tuples or 1-D
float arrays compiled) in, tuples of floats out; math only; no raising, no objects. Every function
of them is compiled (``MODULES``: by the engine's loop and the plant node's build). The package's
namespace holds every public name of its modules (star imports: each module's names are listed once, in the
module), for callers that want the plant's kernels as one.
"""

from __future__ import annotations

from gimbal_plant.kernels.coefficients import *  # noqa: F403
from gimbal_plant.kernels.etdrk4 import *  # noqa: F403
from gimbal_plant.kernels.faults import *  # noqa: F403
from gimbal_plant.kernels.layout import *  # noqa: F403
from gimbal_plant.kernels.limits import *  # noqa: F403
from gimbal_plant.kernels.rigid_body import *  # noqa: F403
from gimbal_plant.kernels.step import *  # noqa: F403
from gimbal_plant.kernels.structure import *  # noqa: F403
from gimbal_plant.kernels.torques import *  # noqa: F403

# The modules above, in the order numba registers them (a module after those it calls): the one list
# of what is compiled, for gimbal_ws.engine.loop_kernels and gimbal_plant.compiled.
MODULES = (
    "layout",
    "limits",
    "torques",
    "faults",
    "rigid_body",
    "etdrk4",
    "structure",
    "step",
    "coefficients",
)
