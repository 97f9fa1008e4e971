"""YAML through libyaml when PyYAML has it (~10-20x faster than the pure-Python loader and emitter,
the same results: a test compares them on a recording's texts), the pure-Python classes otherwise."""

from __future__ import annotations

from typing import Any

import yaml

_SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_SAFE_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


def load_yaml(text: str) -> Any:
    """``yaml.safe_load``."""
    return yaml.load(text, Loader=_SAFE_LOADER)  # noqa: S506 - a safe loader


def dump_yaml(data: Any, **options: Any) -> str:
    """``yaml.safe_dump(data, **options)``."""
    return yaml.dump(data, Dumper=_SAFE_DUMPER, **options)
