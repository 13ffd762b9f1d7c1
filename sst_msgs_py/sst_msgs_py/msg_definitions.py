"""Full ``ros2msg`` message definitions and type hashes, as rosbag2 stores them in MCAP schemas.

A definition is the type's own ``.msg`` text followed, for every nested type
(depth first, each once), by a line of 80 ``=``, ``MSG: pkg/Name`` and that type's
``.msg`` text: the layout of rosbag2's MCAP storage plugin, which Foxglove,
``mcap-ros2-support`` and rosbags parse.

The ``.msg`` files are looked up in ``share/<pkg>/msg/`` under every prefix of
``AMENT_PREFIX_PATH`` and under the interpreter prefix (where the PyPI ROS wheels
install them). If a type is not installed, the definition comes from rosbags'
Jazzy type store (without comments). Pure Python, no rclpy.
"""

from __future__ import annotations

import importlib
import json
import os
import re
import sys
from functools import cache
from pathlib import Path

SEPARATOR = "=" * 80
"""Line between the sections of a nested definition."""

PRIMITIVES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string", "wstring",
})
"""Built-in field types of the ``.msg`` format."""

_TYPE_RE = re.compile(r"^([A-Za-z_][\w]*)(?:/(?:msg/)?([A-Za-z_]\w*))?")


class UnknownMessageTypeError(ValueError):
    """A message type whose definition cannot be found."""


def split_type(msgtype: str) -> tuple[str, str]:
    """``'pkg/msg/Name'`` or ``'pkg/Name'`` -> ``('pkg', 'Name')``; ValueError otherwise."""
    parts = msgtype.strip().split("/")
    if len(parts) == 3 and parts[1] == "msg" and all(parts):
        return parts[0], parts[2]
    if len(parts) == 2 and all(parts):
        return parts[0], parts[1]
    raise UnknownMessageTypeError(f"{msgtype!r} is not a message type name of the form pkg/msg/Name")


def message_class(msgtype: str) -> type:
    """The Python message class of ``pkg/msg/Name`` (imports ``pkg.msg``); UnknownMessageTypeError if not
    importable."""
    pkg, name = split_type(msgtype)
    try:
        return getattr(importlib.import_module(f"{pkg}.msg"), name)
    except (ImportError, AttributeError):
        raise UnknownMessageTypeError(
            f"cannot resolve message type {msgtype}: Python module {pkg}.msg (class {name}) is not installed"
        ) from None


def share_prefixes() -> list[Path]:
    """Prefixes searched for ``share/<pkg>/msg``: AMENT_PREFIX_PATH, then the interpreter's."""
    prefixes = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    for extra in (sys.prefix, sys.base_prefix):
        if Path(extra) not in prefixes:
            prefixes.append(Path(extra))
    return prefixes


def find_interface_file(msgtype: str, suffix: str = ".msg") -> Path | None:
    """Path of the installed ``share/<pkg>/msg/<Name><suffix>`` of ``msgtype``, or None."""
    pkg, name = split_type(msgtype)
    for prefix in share_prefixes():
        path = prefix / "share" / pkg / "msg" / f"{name}{suffix}"
        if path.is_file():
            return path
    return None


def field_types(text: str, package: str) -> list[str]:
    """Nested (non-primitive) types used by the fields of a ``.msg`` text, as ``pkg/Name``, in order."""
    found: list[str] = []
    for raw_line in text.splitlines():
        line = raw_line.split("#", 1)[0].strip()
        if not line:
            continue
        type_token = line.split()[0]
        base = re.split(r"[\[<]", type_token, maxsplit=1)[0]
        if base in PRIMITIVES:
            continue
        match = _TYPE_RE.match(base)
        if not match:
            continue
        if match.group(2):
            dep = f"{match.group(1)}/{match.group(2)}"
        elif base == "Header":
            dep = "std_msgs/Header"
        else:
            dep = f"{package}/{base}"
        if dep not in found:
            found.append(dep)
    return found


def _own_text(msgtype: str) -> str | None:
    path = find_interface_file(msgtype)
    return path.read_text() if path else None


@cache
def _typestore():  # pragma: no cover - used only when a type is not installed
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


@cache
def message_definition(msgtype: str) -> str:
    """The full nested ``ros2msg`` definition of ``msgtype`` (``pkg/msg/Name``).

    Raises UnknownMessageTypeError if neither the installed ``.msg`` files nor
    rosbags' Jazzy type store know the type (or one of its nested types).
    """
    pkg, name = split_type(msgtype)
    text = _own_text(msgtype)
    if text is None:
        return _typestore_definition(f"{pkg}/msg/{name}")
    sections = [text.rstrip("\n")]
    seen = {f"{pkg}/{name}"}
    stack = list(reversed(field_types(text, pkg)))
    while stack:
        dep = stack.pop()
        if dep in seen:
            continue
        seen.add(dep)
        dep_text = _own_text(dep)
        if dep_text is None:
            return _typestore_definition(f"{pkg}/msg/{name}")
        sections.append(f"{SEPARATOR}\nMSG: {dep}\n{dep_text.rstrip(chr(10))}")
        stack.extend(reversed([d for d in field_types(dep_text, dep.split("/")[0]) if d not in seen]))
    return "\n".join(sections) + "\n"


def _typestore_definition(msgtype: str) -> str:
    try:
        store = _typestore()
        text, _ = store.generate_msgdef(msgtype, ros_version=2)
    except Exception as exc:  # rosbags raises its own error classes
        raise UnknownMessageTypeError(
            f"message type {msgtype!r} is not installed (no share/<pkg>/msg/*.msg under "
            f"{', '.join(str(p) for p in share_prefixes())}) and not in rosbags' Jazzy type store") from exc
    return text


@cache
def type_description_hash(msgtype: str) -> str:
    """The ``RIHS01_...`` type hash of ``msgtype`` from its installed ``.json``, or '' if unknown."""
    path = find_interface_file(msgtype, ".json")
    if path is None:
        return ""
    pkg, name = split_type(msgtype)
    try:
        hashes = json.loads(path.read_text()).get("type_hashes", [])
    except (OSError, ValueError):
        return ""
    for item in hashes:
        if item.get("type_name") == f"{pkg}/msg/{name}":
            return str(item.get("hash_string", ""))
    return ""


def has_header_first(msgtype: str) -> bool:
    """True if the first field of ``msgtype`` is a ``std_msgs/Header`` (so its stamp leads the CDR)."""
    text = message_definition(msgtype).split(SEPARATOR, 1)[0]
    for raw_line in text.splitlines():
        line = raw_line.split("#", 1)[0].strip()
        if line:
            return line.split()[0] in ("std_msgs/Header", "std_msgs/msg/Header", "Header")
    return False
