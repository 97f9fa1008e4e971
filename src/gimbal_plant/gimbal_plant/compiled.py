"""The plant's kernels compiled ahead of time (gimbal_common.compiled): the control step, the outputs
of an instant and the ETDRK4 coefficients, as GimbalPlant calls them. ``kernels()``: the compiled
module, or None (GimbalPlant then calls gimbal_plant.kernels interpreted: the same numbers).

What the exported functions take is fixed here: the parameters, the state and the torque row as
tuples of floats, the coefficient table as a C-contiguous (GRID, N_COEFFICIENTS) float64 array and
its ``have`` flags as a bool array (GimbalPlant keeps them so when the module is loaded).
"""

from __future__ import annotations

from types import ModuleType

from gimbal_common.compiled import KernelBuild, load

from gimbal_plant.kernels import MODULES, N_OUTPUTS, N_PARAMS, N_STATE, N_TORQUE_ROW

_PAR, _X, _ROW = (
    f"UniTuple(float64, {N_PARAMS})",
    f"UniTuple(float64, {N_STATE})",
    f"UniTuple(float64, {N_TORQUE_ROW})",
)
_F6 = ", ".join(["float64"] * 6)

BUILD = KernelBuild(
    name="gimbal_plant_kernels_aot",
    modules=tuple(f"gimbal_plant.kernels.{m}" for m in MODULES),
    declared_in=__name__,
    exports={
        "plant_step": (
            "gimbal_plant.kernels.step",
            "plant_step",
            f"Tuple((int64, float64, float64, {_X}))({_PAR}, {_X}, float64, float64, {_F6}, {_ROW},"
            " float64, float64[:, ::1], boolean[::1])",
        ),
        "plant_outputs": (
            "gimbal_plant.kernels.step",
            "plant_outputs",
            f"UniTuple(float64, {N_OUTPUTS})({_PAR}, {_X}, {_F6}, {_ROW})",
        ),
        "etd_coefficients": (
            "gimbal_plant.kernels.coefficients",
            "etd_coefficients",
            f"none({_PAR}, float64, int64, float64[::1])",
        ),
    },
)


def kernels() -> ModuleType | None:
    """The compiled module (loaded once per process), or None where it is not built."""
    return load(BUILD)
