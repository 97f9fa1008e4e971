"""Exceptions that cross a process boundary intact.

A worker process (an engine run's pool, a study's Dask worker) sends a failed run's exception back
pickled. Python pickles an exception as its class called with ``args`` (its message), so one whose
``__init__`` takes other arguments (a field and a rule, a file and a line) cannot be rebuilt: the
parent's unpickling raises, and the pool reports its worker as terminated instead of the error.
"""

from __future__ import annotations

from typing import Any


class PicklableError(Exception):
    """An exception rebuilt from its ``args`` and attributes, without calling its ``__init__``."""

    def __reduce__(self) -> tuple[Any, ...]:
        # the state is set after the object exists (BaseException.__setstate__), so an attribute
        # that refers back to the exception (a list of errors holding it) pickles too
        return (_rebuilt, (type(self), self.args), self.__dict__)


def _rebuilt(cls: type[BaseException], args: tuple[Any, ...]) -> BaseException:
    exc = cls.__new__(cls)
    exc.args = args
    return exc
