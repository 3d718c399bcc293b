"""The output directory of a command line tool, checked before any work is done.

A tool that computes for a minute and then cannot write its results has lost them; so ``--out`` is
created (with its parents) and probed for writing first, and a path that names a file, a directory
that cannot be written, or one that already holds another run's results is refused with one line.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterable
from pathlib import Path

from .errors import InputError


def prepare_out_dir(path: str | Path, option: str = "--out", keep: Iterable[str] = ()) -> Path:
    """Create ``path`` if needed and check that it can take the results; returns it as a Path.

    Parameters
    ----------
    path : str or Path
    option : str
        The option's name, for the message.
    keep : iterable of str
        Files of an earlier run that must not be overwritten: refused if any is present.

    Raises
    ------
    InputError
        Naming the option, the path and why.
    """
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise InputError(f"{option} {out}: exists and is not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
        # os.access is not enough (root, read-only mounts): really create and remove a file.
        fd, probe = tempfile.mkstemp(prefix=".tf-write-probe-", dir=out)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise InputError(f"{option} {out}: cannot write there ({exc.strerror})") from None
    present = [name for name in keep if (out / name).exists()]
    if present:
        raise InputError(
            f"{option} {out}: {out / present[0]} exists (an earlier run's results are never "
            f"overwritten); choose another directory or remove it"
        )
    return out
