"""YAML loading for bag metadata and QoS strings: libyaml's parser where PyYAML was built with it.

``yaml.CSafeLoader`` builds the same objects as ``yaml.safe_load`` (the same safe constructors and
resolver, only the parser is libyaml's C code) in about a tenth of the time; PyYAML's own parser is
the fallback. Errors are :class:`yaml.YAMLError` either way.
"""

from __future__ import annotations

from typing import Any

import yaml

_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def safe_load(text: str) -> Any:
    """``yaml.safe_load(text)``, with libyaml's parser when available."""
    return yaml.load(text, Loader=_LOADER)
