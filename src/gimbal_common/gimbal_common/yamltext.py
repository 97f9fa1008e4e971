"""YAML as people write it and ROS 2 reads it: PyYAML's safe loader and dumper, with the numbers
of YAML 1.2 and of ROS 2's parameter-file parser.

PyYAML follows YAML 1.1, where a float needs a decimal point and a signed exponent: ``1e-3``,
``2.5e3`` and ``1E6`` are text to it, so a scenario's ``torque_constant: 1e-3`` would be refused
("must be a number, got str") where ``--params-file`` in ROS 2 (rcl_yaml_param_parser, by
``strtod``) reads the same line as 0.001. Here they are floats, as in YAML 1.2's core schema; the
dumper quotes text that the loader would read as a number, so what is written reads back as it
was, by this loader and by ROS 2. Everything else is PyYAML's safe schema unchanged.

For the files people write or read (scenarios, studies, tunings, parameter files, ``--set``
values); a recording's own metadata, written and read by the recorder, keeps
``gimbal_ws.recording.yamlio``.
"""

from __future__ import annotations

import re
from typing import Any

import yaml

FLOAT_TAG = "tag:yaml.org,2002:float"
# an exponent without a decimal point or without a sign (YAML 1.1's float resolver needs both)
EXPONENT_FLOAT = re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$")


class Loader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that also reads ``1e-3``, ``2.5e3``, ``1E6`` as floats."""


class Dumper(yaml.SafeDumper):
    """``yaml.SafeDumper`` that quotes the text ``Loader`` would read as such a float."""


for _cls in (Loader, Dumper):
    _cls.add_implicit_resolver(FLOAT_TAG, EXPONENT_FLOAT, list("-+.0123456789"))


def load(text: str) -> Any:
    """``yaml.safe_load`` with the floats of YAML 1.2 (raises ``yaml.YAMLError``)."""
    return yaml.load(text, Loader=Loader)  # noqa: S506 - a safe loader


def compose(text: str) -> yaml.Node | None:
    """The node tree of ``text`` (``yaml.compose``), its scalars resolved as ``load`` resolves them."""
    return yaml.compose(text, Loader=Loader)


def construct(node: yaml.Node) -> Any:
    """The data of a node tree from ``compose``."""
    loader = Loader("")
    try:
        return loader.construct_document(node)
    finally:
        loader.dispose()


def dump(data: Any, **options: Any) -> str:
    """``yaml.safe_dump(data, **options)``, text that would read as a number quoted."""
    return yaml.dump(data, Dumper=Dumper, **options)
