"""`--param NODE:NAME=VALUE` checked before anything starts, against what each node declares.

The declared parameters come from the tables the nodes themselves declare from (one source:
``sim_node.DEFAULTS`` / ``DESCRIPTIONS``, ``radio_relay_node.PARAMETERS``,
``slam_node.PARAMETERS``, ``explore_node.PARAMETERS``, ``merge_node.DEFAULTS`` /
``DESCRIPTIONS``); ``tests/test_declared_parameters.py`` constructs each node and checks that
it declares exactly these names, so the table cannot drift from the node.
"""

from __future__ import annotations

import importlib

# node -> (module, table attribute(s)). A table maps name -> default or name -> (default, text);
# a DESCRIPTIONS table adds names declared with a dynamic type (their default is a list).
_TABLES = {
    "sim": ("sar_sim.sim_node", ("DEFAULTS", "DESCRIPTIONS")),
    "radio_relay": ("sar_sim.radio_relay_node", ("PARAMETERS",)),
    "slam": ("sar_slam.slam_node", ("PARAMETERS",)),
    "explore": ("sar_explore.explore_node", ("PARAMETERS",)),
    "merge": ("sar_merge.merge_node", ("DEFAULTS", "DESCRIPTIONS")),
}
PARAM_NODES = tuple(_TABLES)
# Parameters rclpy gives every node (the launcher may set them too).
IMPLICIT = {"use_sim_time": False}
_ANY_LIST = object()   # a parameter declared with a dynamic type (any list)


class ParameterCheckError(ValueError):
    """An override names an unknown node or parameter, or has the wrong type."""


def declared_parameters(node: str) -> dict[str, object]:
    """{name: default} the node declares (``_ANY_LIST`` for a dynamically typed list).

    Raises:
        ParameterCheckError: unknown node.
    """
    if node not in _TABLES:
        raise ParameterCheckError(f"--param: unknown node {node!r} (one of "
                                  f"{', '.join(PARAM_NODES)})")
    module_name, attrs = _TABLES[node]
    module = importlib.import_module(module_name)
    out: dict[str, object] = dict(IMPLICIT)
    for i, attr in enumerate(attrs):
        table = getattr(module, attr)
        for name, entry in table.items():
            if i == 0:
                out[name] = entry[0] if isinstance(entry, tuple) else entry
            else:
                out.setdefault(name, _ANY_LIST)
    return out


def _type_name(value) -> str:
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int):
        return "integer"
    if isinstance(value, float):
        return "double"
    if isinstance(value, str):
        return "string"
    if isinstance(value, list | tuple):
        inner = {_type_name(v) for v in value}
        return f"{inner.pop()} array" if len(inner) == 1 else "array"
    return type(value).__name__


def _article(noun: str) -> str:
    return ("an " if noun[0] in "aeiou" else "a ") + noun


def _matches(default, value) -> bool:
    """Would rclpy accept `value` for a parameter declared with `default`?"""
    if default is _ANY_LIST:
        return isinstance(value, list)
    if isinstance(default, bool) or isinstance(value, bool):
        return isinstance(default, bool) and isinstance(value, bool)
    if isinstance(default, float):
        return isinstance(value, int | float)   # -p x:=1 is an integer; rclpy widens it
    if isinstance(default, int):
        return isinstance(value, int)
    if isinstance(default, str):
        return isinstance(value, str)
    if isinstance(default, list | tuple):
        if not isinstance(value, list):
            return False
        if not default or not value:
            return True
        return all(_matches(default[0], v) for v in value)
    return True


def check_overrides(overrides: dict[str, dict[str, object]]) -> None:
    """Every {node: {name: value}} names a declared parameter with a value of its type.

    Raises:
        ParameterCheckError: with the one-line reason.
    """
    for node, values in overrides.items():
        declared = declared_parameters(node)
        for name, value in values.items():
            if name not in declared:
                near = sorted(n for n in declared if n.split("_")[0] == name.split("_")[0])
                hint = f" (did you mean {', '.join(near[:3])}?)" if near else ""
                raise ParameterCheckError(f"--param {node}:{name}: {node} declares no "
                                          f"parameter {name!r}{hint}")
            default = declared[name]
            if not _matches(default, value):
                want = "list" if default is _ANY_LIST else _type_name(default)
                raise ParameterCheckError(f"--param {node}:{name}={value!r}: {name} is "
                                          f"{_article(want)}, got "
                                          f"{_article(_type_name(value))}")
