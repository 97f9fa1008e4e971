"""What the compiled loop is built from, for numba's JIT (gimbal_ws.engine.jit) and the ahead-of-time
build (gimbal_ws.engine.aot) alike: the kernel modules, the kernels compiled into their callers (INLINE),
their registration with numba, the entry points of the coefficient and limit-count kernels, and the
intrinsic that hands the loop unowned array views. numba is imported only inside the functions
that need it. An edit here is an edit of both builds: each one's cache key covers this file.
"""

from __future__ import annotations

import inspect
from types import ModuleType

import gimbal_plant.kernels


def kernel_modules() -> tuple[ModuleType, ...]:
    """The modules whose every function is compiled: the components' kernels and the loop."""
    import importlib

    import gimbal_common.delay_line
    import gimbal_common.faults
    import gimbal_common.timeouts
    import gimbal_control.kernels
    import gimbal_sensors.kernels
    from gimbal_plant.kernels import MODULES

    from gimbal_ws.engine import steploop

    # gimbal_plant.kernels by job (MODULES; its package namespace holds no function of its own);
    # gimbal_common.faults: the F_* layout the kernels read; gimbal_common.timeouts: the gyro
    # timeout's and the watchdog's rules (Python-only helpers of both are registered but never
    # called from the loop, so never compiled); gimbal_common.delay_line: the transport delays
    plant = tuple(importlib.import_module(f"gimbal_plant.kernels.{m}") for m in MODULES)
    kernels = *plant, gimbal_sensors.kernels, gimbal_control.kernels
    common = gimbal_common.delay_line, gimbal_common.faults, gimbal_common.timeouts
    return (*kernels, *common, steploop)


# Kernels compiled into each of their callers (numba's forceinline: LLVM's alwaysinline) instead of
# called as functions of their own. A call between compiled kernels passes every argument
# flattened (the plant's N_PARAMS parameters as many floats on the stack), and LLVM does not inline
# functions this large by itself: the plant step with its ETDRK4 substep's four nonlinear
# remainders, their rigid-body accelerations and joint torques, the outputs, the gyro step, the
# pick-off and the controller's channel chain cost most of the loop's time beyond the arithmetic
# (bench/loop_speed.py); the transport delays' pushes, every step, are inlined alike. A kernel
# called from one of these inherits the flag. numba's own
# inline="always" (at its IR level, each copy typed again) gave the same speed for the remainder
# chain at twice the compile time.
INLINE = frozenset(
    {
        "gimbal_plant.kernels.etdrk4.remainder",
        "gimbal_plant.kernels.etdrk4.etdrk4_substep",
        "gimbal_plant.kernels.step.plant_step",
        "gimbal_plant.kernels.step.plant_outputs",
        "gimbal_sensors.kernels.gyro_step",
        "gimbal_sensors.kernels.gyro_output",
        "gimbal_sensors.kernels.pickoff_measure",
        "gimbal_control.kernels.controller_step",
        "gimbal_plant.kernels.torques.joint_torques",
        "gimbal_plant.kernels.torques.joint_loads",
        "gimbal_plant.kernels.rigid_body.accelerations_fast",
        "gimbal_control.kernels._serve",
        "gimbal_control.kernels.channel_step",
        "gimbal_control.kernels.pi_update",
        "gimbal_control.kernels.filter_update",
        "gimbal_control.kernels.biquad_step",
        "gimbal_common.delay_line.delay_push",
        "gimbal_common.delay_line.delay2",
        "gimbal_common.delay_line.delay3",
    }
)
_REGISTERED = False


def register_kernels() -> None:
    """Every function of the kernel modules registered with numba (``register_jitable``; INLINE
    ones forced inline into their callers), once per process (the engine's loop and
    gimbal_ws.analysis.allan both compile over them)."""
    global _REGISTERED
    if _REGISTERED:
        return
    from numba.extending import register_jitable

    for m in kernel_modules():
        for _name, f in inspect.getmembers(m, inspect.isfunction):
            if f.__module__ == m.__name__:
                if f"{m.__name__}.{f.__name__}" in INLINE:
                    register_jitable(forceinline=True)(f)
                else:
                    register_jitable(f)
    _REGISTERED = True


def limit_counts_entry(v, q, q_d, voltage_limit, current_limit, resistance, back_emf, travel):
    return gimbal_plant.kernels.limit_counts(
        v, q, q_d, voltage_limit, current_limit, resistance, back_emf, travel
    )


def coefficients_entry(par, h, g, out):
    gimbal_plant.kernels.etd_coefficients(par, h, g, out)


def make_unowned():
    from numba.core import cgutils, types
    from numba.extending import intrinsic

    @intrinsic
    def unowned(typingctx, args):
        """The tuple ``args`` with each array replaced by a view of the same memory without an owner
        (meminfo NULL). numba keeps an array's owner alive by reference counting: every view taken
        and every array handed to a kernel costs an atomic increment and decrement, tens of ns each
        on this machine and ~100 per step. The loop's arrays are owned by its caller for the whole
        call and nothing of them escapes it, so the counting is not needed there."""

        def codegen(context, builder, sig, llargs):
            (tup,) = llargs
            items = []
            for i, ty in enumerate(args.types):
                v = builder.extract_value(tup, i)
                if isinstance(ty, types.Array):
                    a = context.make_array(ty)(context, builder, value=v)
                    a.meminfo = cgutils.get_null_value(a.meminfo.type)
                    a.parent = cgutils.get_null_value(a.parent.type)
                    v = a._getvalue()
                else:
                    context.nrt.incref(builder, ty, v)
                items.append(v)
            return context.make_tuple(builder, sig.return_type, items)

        return args(args), codegen

    return unowned
