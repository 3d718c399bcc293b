"""Full ``ros2msg`` message definitions and type hashes from the installed ``.msg`` files.

A bag must be decodable without the ROS packages that wrote it, so each MCAP schema
carries the main ``.msg`` text followed by every type it depends on, recursively, each
introduced by a line of 80 ``=`` and ``MSG: pkg/Type``. The order is the one rosbag2's
``LocalMessageDefinitionSource`` produces: depth first, dependencies of a type in sorted
order, each type once.
"""

from __future__ import annotations

import json
import os
import re
from functools import cache
from pathlib import Path

from tf_bag.errors import BagError

DELIMITER = '=' * 80 + '\n'
PRIMITIVES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32',
    'uint32', 'int64', 'uint64', 'string', 'wstring',
})
_NAME = re.compile(r'^([A-Za-z][A-Za-z0-9_]*)/(?:(msg)/)?([A-Za-z][A-Za-z0-9_]*)$')


def split_type(msgtype: str) -> tuple[str, str, str]:
    """Split ``pkg/msg/Type`` or ``pkg/Type`` into (package, ``msg``, Type).

    Raises
    ------
    BagError
        When the name is not a ROS message type name.
    """
    match = _NAME.match(msgtype)
    if not match:
        raise BagError(f'message type {msgtype!r} is not of the form pkg/msg/Type or pkg/Type')
    return match.group(1), 'msg', match.group(3)


def _share_dirs() -> list[Path]:
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    return [Path(p) / 'share' for p in prefixes]


def _find(package: str, name: str, suffix: str) -> Path | None:
    for share in _share_dirs():
        path = share / package / 'msg' / f'{name}{suffix}'
        if path.is_file():
            return path
    return None


def _dependencies(text: str, package: str) -> set[str]:
    deps = set()
    for raw in text.splitlines():
        line = raw.split('#', 1)[0].strip()
        if not line:
            continue
        field_type = line.split()[0]
        # Constants ("uint8 DEBUG=10") are primitive; bounded strings ("string<=8") and
        # arrays ("Point[]", "float64[9]", "int32[<=3]") reduce to their base type.
        base = re.split(r'[\[<]', field_type, maxsplit=1)[0]
        if base in PRIMITIVES:
            continue
        if base == 'Header':
            deps.add('std_msgs/Header')
        elif '/' in base:
            pkg, _, name = split_type(base)
            deps.add(f'{pkg}/{name}')
        else:
            deps.add(f'{package}/{base}')
    return deps


@cache
def _load(type_name: str) -> tuple[str, tuple[str, ...]]:
    package, _, name = split_type(type_name)
    path = _find(package, name, '.msg')
    if path is None:
        searched = ', '.join(str(s) for s in _share_dirs()) or '(AMENT_PREFIX_PATH is empty)'
        raise BagError(f'no definition {package}/msg/{name}.msg under {searched}')
    text = path.read_text(encoding='utf-8')
    return text, tuple(sorted(_dependencies(text, package)))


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
            raise BagError(f'message definition of {msgtype} nests deeper than 50 levels')
        text, deps = _load(type_name)
        out = text
        for dep in deps:
            if dep not in seen:
                seen.add(dep)
                out += '\n' + DELIMITER + f'MSG: {dep}\n' + append(dep, depth - 1)
        return out

    package, _, name = split_type(msgtype)
    return append(f'{package}/{name}', 50)


def type_description_hash(msgtype: str) -> str:
    """The ``RIHS01_...`` type hash generated at build time, or ``''`` if not installed."""
    package, _, name = split_type(msgtype)
    path = _find(package, name, '.json')
    if path is None:
        return ''
    try:
        hashes = json.loads(path.read_text(encoding='utf-8'))['type_hashes']
    except (ValueError, KeyError, TypeError):
        return ''
    wanted = f'{package}/msg/{name}'
    for entry in hashes:
        if entry.get('type_name') == wanted:
            return str(entry.get('hash_string', ''))
    return ''
