"""Per-process memos of a run's set-up: values built from plain data (parameter dicts, signal
specs), reused by later runs of the same process while the data are equal (a study's runs differ in
a few parameters; building every parameter object and sampling every signal again was most of a
run's set-up)."""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Any, TypeVar

T = TypeVar("T")


_PLAIN = frozenset({float, int, bool, str, type(None)})  # values that are their own key (with their type)


def freeze(value: Any) -> Hashable:
    """A hashable key equal for equal plain data of the same types (True, 1 and 1.0 differ: a
    parameter's check depends on its type). A run looks up each of its parameter dicts (tens of
    numbers) several times: the plain values are keyed inline, not by a call each."""
    t = type(value)
    if t in _PLAIN:
        return (t, value)
    if isinstance(value, dict):
        items = [(str(k), (type(v), v) if type(v) in _PLAIN else freeze(v)) for k, v in value.items()]
        items.sort()
        return (dict, tuple(items))
    if isinstance(value, list | tuple):
        return (t, tuple([(type(v), v) if type(v) in _PLAIN else freeze(v) for v in value]))
    return (t, value)


class Memo:
    """A least-recently-used cache of at most ``size`` values. Its values are shared: callers treat
    them as read-only (frozen objects, arrays flagged read-only)."""

    def __init__(self, size: int) -> None:
        self.size = size
        self._items: OrderedDict[Hashable, Any] = OrderedDict()

    def get(self, key: Hashable, make: Callable[[], T]) -> T:
        try:
            value = self._items[key]
        except KeyError:
            value = self._items[key] = make()
            if len(self._items) > self.size:
                self._items.popitem(last=False)
            return value
        self._items.move_to_end(key)
        return value

    def find(self, key: Hashable) -> Any:
        """The value kept for ``key``, or None."""
        return self._items.get(key)

    def put(self, key: Hashable, value: Any) -> None:
        """Keep ``value`` for ``key`` (in place of any value it had)."""
        self._items[key] = value
        self._items.move_to_end(key)
        if len(self._items) > self.size:
            self._items.popitem(last=False)

    def clear(self) -> None:
        self._items.clear()


# Parameter objects and flat defaults of recent parameter classes (frozen dataclasses, so shared): a
# study's runs share the gyro and controller parameters, and a run's loops its plant parameters.
_PARAMS = Memo(64)


def params(cls: type, flat: dict[str, Any], source: str) -> Any:
    """``cls.from_flat(flat, source)``: the same object for equal dicts (a refused dict raises every
    time). A dict of the same names as the last one built of ``cls`` is built from that object
    (``with_flat`` of the names whose values changed, with their types: a study's runs differ in a
    few parameters), so only its changed sections are validated again."""
    key = (cls, freeze(flat))

    def make() -> Any:
        items, last = key[1][1], _PARAMS.find((cls, "last"))
        changes = None if last is None else _changes(last[0], items, flat)
        if changes is None:
            obj = cls.from_flat(dict(flat), source=source)
        else:
            obj = last[1].with_flat(changes, source=source)
        _PARAMS.put((cls, "last"), (items, obj))  # the last object built of cls, with its dict's items
        return obj

    return _PARAMS.get(key, make)


def _changes(before: tuple, items: tuple, flat: dict[str, Any]) -> dict[str, Any] | None:
    """The entries of ``flat`` (frozen: ``items``) whose value or type differs from ``before``'s
    (the same names, sorted alike), or None when the names differ."""
    if len(before) != len(items):
        return None
    changes = {}
    for (old_name, old), (name, new) in zip(before, items, strict=True):
        if old_name != name or name not in flat:
            return None
        if old != new:
            changes[name] = flat[name]
    return changes


def flat_defaults(cls: type) -> dict[str, Any]:
    """A copy of ``cls().to_flat()`` (built once per process; its lists copied too)."""
    flat = _PARAMS.get((cls, "defaults"), lambda: cls().to_flat())
    return {k: list(v) if isinstance(v, list) else v for k, v in flat.items()}


def flat_of(obj: Any) -> dict[str, Any]:
    """A copy of ``obj.to_flat()`` of a frozen parameter object (built once for equal objects: a
    run's loops each record their plant's parameters; its lists copied too)."""
    flat = _PARAMS.get(("flat", obj), obj.to_flat)
    return {k: list(v) if isinstance(v, list) else v for k, v in flat.items()}
