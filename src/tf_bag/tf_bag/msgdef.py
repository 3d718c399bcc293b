"""Full ``ros2msg`` message definitions and type hashes from the installed ``.msg`` files.

A bag must be decodable without the ROS packages that wrote it, so each MCAP schema
carries the main ``.msg`` text followed by every type it depends on, recursively, each
introduced by a line of 80 ``=`` and ``MSG: pkg/Type``. The order is the one rosbag2's
``LocalMessageDefinitionSource`` produces: depth first, dependencies of a type in sorted
order, each type once.

The ``.msg`` (and ``.srv``) text is parsed by rosbags' message parser
(:func:`rosbags.typesys.get_types_from_msg`), which resolves each field's type (a bare name in the
owner's package, ``Header``, nested arrays and sequences) and rejects an invalid definition. It
replaced a hand-written regular-expression scan that was faster (timeit, the five node-suite types and
their dependencies uncached: about 5 ms against 60-95 ms with rosbags' parser, 15x); the cost is paid
once per type and process (the result is cached), next to a process start of a second or more.

Kept here, because rosbags' :meth:`~rosbags.typesys.store.Typestore.generate_msgdef` does another job:
it *regenerates* a definition from the field list of its own type store (no comments, constants
rewritten, dependencies in first-use order, only the types bundled with rosbags or registered). rosbag2
stores the installed files' text, and so does this module, so a schema here is the same bytes rosbag2
writes for the installed types, for any installed package. The ``RIHS01`` hash is read from the
``.json`` rosidl generated at build time (the hash rmw announces); ``test/bag/test_rosbags_parity.py``
checks it against rosbags' own ``hash_rihs01``.
"""

from __future__ import annotations

import json
import os
import re
from functools import cache
from pathlib import Path

from rosbags.interfaces import Nodetype
from rosbags.typesys import TypesysError, get_types_from_msg

from tf_bag.errors import BagError

DELIMITER = "=" * 80 + "\n"
_NAME = re.compile(r"^([A-Za-z][A-Za-z0-9_]*)/(?:(msg)/)?([A-Za-z][A-Za-z0-9_]*)$")
# The message types rosidl generates for a service: its request, response and introspection event.
_SRV_NAME = re.compile(r"^([A-Za-z][A-Za-z0-9_]*)/srv/([A-Za-z][A-Za-z0-9_]*)_(Request|Response|Event)$")


def split_type(msgtype: str) -> tuple[str, str, str]:
    """Split ``pkg/msg/Type`` or ``pkg/Type`` into (package, ``msg``, Type), and a service's message
    types ``pkg/srv/X_Request``, ``pkg/srv/X_Response``, ``pkg/srv/X_Event`` into (package, ``srv``,
    ``X_Event``).

    Raises
    ------
    BagError
        When the name is not a ROS message type name.
    """
    srv = _SRV_NAME.match(msgtype)
    if srv:
        return srv.group(1), "srv", f"{srv.group(2)}_{srv.group(3)}"
    match = _NAME.match(msgtype)
    if not match:
        raise BagError(
            f"message type {msgtype!r} is not of the form pkg/msg/Type, pkg/Type or pkg/srv/Service_Event"
        )
    return match.group(1), "msg", match.group(3)


def _share_dirs() -> list[Path]:
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    return [Path(p) / "share" for p in prefixes]


def _find(package: str, name: str, suffix: str, sub: str = "msg") -> Path | None:
    for share in _share_dirs():
        path = share / package / sub / f"{name}{suffix}"
        if path.is_file():
            return path
    return None


def _referenced(desc: tuple) -> str | None:
    """The ``pkg/msg/Type`` a rosbags field description refers to (inside arrays too), or None."""
    kind, arg = desc
    if kind == Nodetype.NAME:
        return arg
    if kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
        return _referenced(arg[0])
    return None


def _dependencies(text: str, package: str, name: str, path: Path) -> set[str]:
    """The ``pkg/Type`` names the fields of ``text`` refer to (a ``.srv``: both of its parts)."""
    # A .srv is a request and a response separated by '---'; each part is a message of the package.
    parts = re.split(r"^---[ \t]*$", text, flags=re.MULTILINE)
    deps: set[str] = set()
    for i, part in enumerate(parts):
        owner = f"{package}/msg/{name}" if len(parts) == 1 else f"{package}/msg/{name}_part{i}"
        try:
            types = get_types_from_msg(part, owner)
        except TypesysError as exc:
            raise BagError(f"{path}: not a valid message definition: {exc}") from None
        for _consts, fields in types.values():
            for _field, desc in fields:
                ref = _referenced(desc)
                if ref is not None:
                    deps.add(ref.replace("/msg/", "/", 1))
    return deps


@cache
def _load(type_name: str) -> tuple[str, tuple[str, ...]]:
    package, sub, name = split_type(type_name)
    if sub == "srv":
        # rosbag2 (Jazzy) stores a service event's definition as the service's .srv text, then its
        # dependencies: the request, '---', the response.
        service = name.rsplit("_", 1)[0]
        path = _find(package, service, ".srv", "srv")
        if path is None:
            searched = ", ".join(str(s) for s in _share_dirs()) or "(AMENT_PREFIX_PATH is empty)"
            raise BagError(f"no definition {package}/srv/{service}.srv under {searched}")
        text = path.read_text(encoding="utf-8")
        return text, tuple(sorted(_dependencies(text, package, service, path)))
    path = _find(package, name, ".msg")
    if path is None:
        searched = ", ".join(str(s) for s in _share_dirs()) or "(AMENT_PREFIX_PATH is empty)"
        raise BagError(f"no definition {package}/msg/{name}.msg under {searched}")
    text = path.read_text(encoding="utf-8")
    return text, tuple(sorted(_dependencies(text, package, name, path)))


def full_definition(msgtype: str) -> str:
    """The concatenated ``ros2msg`` definition of ``msgtype`` and all its dependencies.

    Parameters
    ----------
    msgtype
        ``pkg/msg/Type`` (or ``pkg/Type``).

    Raises
    ------
    BagError
        When a ``.msg`` file of the type or of a dependency is not installed.
    """
    seen: set[str] = set()

    def append(type_name: str, depth: int) -> str:
        if depth <= 0:
            raise BagError(f"message definition of {msgtype} nests deeper than 50 levels")
        text, deps = _load(type_name)
        out = text
        for dep in deps:
            if dep not in seen:
                seen.add(dep)
                out += "\n" + DELIMITER + f"MSG: {dep}\n" + append(dep, depth - 1)
        return out

    package, sub, name = split_type(msgtype)
    return append(f"{package}/srv/{name}" if sub == "srv" else f"{package}/{name}", 50)


def type_description_hash(msgtype: str) -> str:
    """The ``RIHS01_...`` type hash generated at build time, or ``''`` if not installed."""
    package, sub, name = split_type(msgtype)
    path = _find(package, name.rsplit("_", 1)[0] if sub == "srv" else name, ".json", sub)
    if path is None:
        return ""
    try:
        hashes = json.loads(path.read_text(encoding="utf-8"))["type_hashes"]
    except (ValueError, KeyError, TypeError):
        return ""
    wanted = f"{package}/{sub}/{name}"
    for entry in hashes:
        if entry.get("type_name") == wanted:
            return str(entry.get("hash_string", ""))
    return ""
