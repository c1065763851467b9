"""ROS 2 YAML parameter files (the ``ros__parameters`` layout of rcl_yaml_param_parser)."""

from __future__ import annotations

import os
from pathlib import Path

import yaml


class ParameterFileError(ValueError):
    """A parameter file is unreadable or not in the ROS 2 layout."""


def _flatten(prefix: str, value, out: dict) -> None:
    if isinstance(value, dict):
        for k, v in value.items():
            _flatten(f"{prefix}.{k}" if prefix else str(k), v, out)
    else:
        out[prefix] = value


def load_parameter_file(path: str | os.PathLike, node_name: str,
                        namespace: str = "") -> dict:
    """Parameters for one node from a ROS 2 parameter file, nested names joined by dots.

    Entries apply in rcl order of precedence: ``/**`` first, then the bare node name, then
    ``/<namespace>/<node>`` (also ``<namespace>/<node>`` and ``/**/<node>``).

    Raises:
        ParameterFileError: unreadable file, bad YAML, or an entry without ``ros__parameters``.
    """
    p = Path(path)
    try:
        doc = yaml.safe_load(p.read_text()) or {}
    except OSError as e:
        raise ParameterFileError(f"{p}: cannot read ({e.strerror or e})") from None
    except UnicodeDecodeError:
        raise ParameterFileError(f"{p}: not a text file (a parameter YAML is expected)") \
            from None
    except yaml.YAMLError as e:
        raise ParameterFileError(f"{p}: not valid YAML ({str(e).splitlines()[0]})") from None
    if not isinstance(doc, dict):
        raise ParameterFileError(f"{p}: top level must be a mapping of node names")
    ns = namespace.strip("/")
    keys = ["/**", "**", node_name, f"/**/{node_name}"]
    if ns:
        keys += [f"{ns}/{node_name}", f"/{ns}/{node_name}"]
    else:
        keys += [f"/{node_name}"]
    params: dict = {}
    for key in keys:
        if key in doc:
            entry = doc[key]
            if not isinstance(entry, dict) or "ros__parameters" not in entry:
                raise ParameterFileError(f"{p}: entry '{key}' has no 'ros__parameters'")
            _flatten("", entry["ros__parameters"] or {}, params)
    return params
