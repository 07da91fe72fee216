"""Why a library file could not be read, and whether that is a property of the file (no bpy here).

Two kinds of reasons, each a ``ValueError`` whose message names the file:

* a fault of the file's content (random bytes, truncated, no faces): the index
  records it, and the file is not read again until it changes;
* :class:`EnvironmentProblem`: not the file's fault (a module this process
  lacks, such as bpy; permission denied; the file gone mid-run). It is
  reported and never recorded, so the next run where it is solved reads the file.

:func:`shown` gives a path as text that can always be printed or stored,
whatever bytes its name holds (``b'caf\\xe9.off'`` on Linux is ``caf\\xe9.off``).
"""

from __future__ import annotations

import os

__all__ = ["EnvironmentProblem", "shown", "shown_name", "undecodable"]


class EnvironmentProblem(ValueError):
    """A file not read for a reason outside its content; reported, never recorded in the index."""


def shown(path: str) -> str:
    """``path`` as printable text: bytes that are not UTF-8 appear as ``\\xNN`` escapes."""
    return os.fsencode(path).decode("utf-8", "backslashreplace")


def shown_name(path: str) -> str:
    """The file name of ``path`` as printable text (see :func:`shown`)."""
    return shown(os.path.basename(path))


def undecodable(path: str) -> bool:
    """True when ``path`` holds bytes that are not UTF-8 (Linux file names can): the index stores text."""
    try:
        path.encode("utf-8")
    except UnicodeEncodeError:
        return True
    return False
