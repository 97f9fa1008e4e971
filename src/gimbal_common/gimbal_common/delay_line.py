"""Transport delays of whole samples: the fixed-length FIFOs of the gyro's output, the pick-off's
reading and the drive's voltage (docs/model.md#transport-delays). No rclpy; kernels (the rules of
gimbal_plant.kernels), compiled with the engine's loop.

A delay of n samples returns, at sample j, the value pushed at sample j - n. Its line is n + 2
floats: (n, the ring's next slot, the ring of the last n values); a component's lines lie back to
back in one float container (a list in the interpreter, an array compiled), per axis in the
component's axis order, so a line says its own length and an undelayed axis is the single float
0.0. The ring is the one kernel state written in place: a returned tuple would copy the whole
ring every sample, and a compiled tuple's length is fixed when it is compiled, a delay's is not.
"""

from __future__ import annotations


def new_lines(counts) -> list[float]:
    """Lines of ``counts`` samples (whole numbers >= 0), back to back, every ring at 0.0."""
    out: list[float] = []
    for n in counts:
        n = int(n)
        out += [float(n)] if n == 0 else [float(n), 0.0] + [0.0] * n
    return out


def delay_push(line, at: int, x: float) -> tuple[float, int]:
    """(the value pushed n samples ago, the next line's offset) for the line at ``at``, x taking its
    place in the ring; n = 0 gives x itself (and touches nothing)."""
    n = int(line[at])
    if n == 0:
        return x, at + 1
    slot = int(line[at + 1])
    out = line[at + 2 + slot]
    line[at + 2 + slot] = x
    line[at + 1] = float(slot + 1 if slot + 1 < n else 0)
    return out, at + 2 + n


def delay_fill(line, at: int, x: float) -> int:
    """Fill the line at ``at`` with x (the signal held at x before the first sample); the next
    line's offset."""
    n = int(line[at])
    if n == 0:
        return at + 1
    for i in range(n):
        line[at + 2 + i] = x
    return at + 2 + n


def delay2(line, a: float, b: float) -> tuple[float, float]:
    """Two axes (a component's first two lines) delayed: delay_push on each."""
    a, at = delay_push(line, 0, a)
    b, _ = delay_push(line, at, b)
    return a, b


def delay3(line, a: float, b: float, c: float) -> tuple[float, float, float]:
    """Three axes (a component's first three lines) delayed: delay_push on each."""
    a, at = delay_push(line, 0, a)
    b, at = delay_push(line, at, b)
    c, _ = delay_push(line, at, c)
    return a, b, c


def fill2(line, a: float, b: float) -> None:
    """delay_fill on a component's first two lines."""
    delay_fill(line, delay_fill(line, 0, a), b)


def fill3(line, a: float, b: float, c: float) -> None:
    """delay_fill on a component's first three lines."""
    delay_fill(line, delay_fill(line, delay_fill(line, 0, a), b), c)
