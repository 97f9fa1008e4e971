"""The controller's kernel compiled ahead of time (gimbal_common.compiled), as GimbalController calls
it. ``kernels()``: the compiled module, or None (GimbalController then calls gimbal_control.kernels
interpreted: the same numbers). Parameters and state travel as tuples of floats.
"""

from __future__ import annotations

from types import ModuleType

from gimbal_common.compiled import KernelBuild, load

from gimbal_control.kernels import N_CONTROLLER_PARAMS, N_CONTROLLER_STATE

_P, _S = f"UniTuple(float64, {N_CONTROLLER_PARAMS})", f"UniTuple(float64, {N_CONTROLLER_STATE})"

BUILD = KernelBuild(
    name="gimbal_control_kernels_aot",
    modules=("gimbal_control.kernels",),
    declared_in=__name__,
    exports={
        "controller_step": (
            "gimbal_control.kernels",
            "controller_step",
            f"Tuple((int64, float64, float64, float64, {_S}))({_P}, {_S}, "
            + ", ".join(["float64"] * 10)
            + ")",
        ),
    },
)


def kernels() -> ModuleType | None:
    """The compiled module (loaded once per process), or None where it is not built."""
    return load(BUILD)
