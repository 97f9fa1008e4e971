"""The gyro's and the pick-off's kernels compiled ahead of time (gimbal_common.compiled), as RateGyro
and RatePickoff call them. ``kernels()``: the compiled module, or None (they then call
gimbal_sensors.kernels interpreted: the same numbers).

What the exported functions take is fixed here: parameters and state as tuples of floats, the
draws as a C-contiguous float64 array (empty where the kernel draws none).
"""

from __future__ import annotations

from types import ModuleType

from gimbal_common.compiled import KernelBuild, load

from gimbal_sensors.kernels import N_GYRO_PARAMS, N_GYRO_STATE, N_PICKOFF_PARAMS

_GP, _GS = f"UniTuple(float64, {N_GYRO_PARAMS})", f"UniTuple(float64, {N_GYRO_STATE})"
_OUT = f"Tuple(({_GS}, UniTuple(float64, 3), int64))"

BUILD = KernelBuild(
    name="gimbal_sensors_kernels_aot",
    modules=("gimbal_sensors.kernels", "gimbal_common.faults"),
    declared_in=__name__,
    exports={
        "gyro_init": (
            "gimbal_sensors.kernels",
            "gyro_init",
            f"{_OUT}({_GP}, float64, float64, float64, float64[::1], int64)",
        ),
        "gyro_step": (
            "gimbal_sensors.kernels",
            "gyro_step",
            f"{_OUT}({_GP}, {_GS}, float64, float64, float64, float64[::1], int64)",
        ),
        "pickoff_measure": (
            "gimbal_sensors.kernels",
            "pickoff_measure",
            f"Tuple((float64, float64, int64))(UniTuple(float64, {N_PICKOFF_PARAMS}), float64, float64,"
            " float64, float64, float64[::1], int64)",
        ),
    },
)


def kernels() -> ModuleType | None:
    """The compiled module (loaded once per process), or None where it is not built."""
    return load(BUILD)
