"""The package's log: Python's ``logging``, one logger per module below this package's (no bpy here).

Every failure is logged with its traceback (:func:`failure`); the one-line messages a user sees
(stderr, the operator's report) are not changed by it. Nothing is shown unless a handler is
added (:func:`add`): the command line's ``--log FILE`` and ``-v``, and inside Blender the system
console and ``reeb_addon.log`` in the extension's user folder (:mod:`.ui.registration`).
A worker process (:mod:`.library.describers`) sends its traceback back as text; the process that
asked logs it.
"""

from __future__ import annotations

import logging

__all__ = ["FORMAT", "add", "failure", "package_logger", "remove"]

FORMAT = "%(asctime)s %(levelname)s %(name)s: %(message)s"


def package_logger() -> logging.Logger:
    """The logger every module of this package logs below (``reeb_addon``, or its name in an extension)."""
    return logging.getLogger(__package__)


# Without a handler of its own, logging's last resort would print warnings and their tracebacks on stderr.
package_logger().addHandler(logging.NullHandler())


def add(handler: logging.Handler, level: int = logging.DEBUG) -> logging.Handler:
    """Send the package's records at ``level`` and above to ``handler`` (formatted with :data:`FORMAT`)."""
    handler.setFormatter(logging.Formatter(FORMAT))
    handler.setLevel(level)
    log = package_logger()
    log.addHandler(handler)
    log.setLevel(logging.DEBUG)          # each handler keeps to its own level
    return handler


def remove(handler: logging.Handler) -> None:
    package_logger().removeHandler(handler)
    handler.close()


def failure(log: logging.Logger, message: str, detail: str | None = None) -> None:
    """Log a failure's one-line ``message`` with its traceback (``detail``, or the exception being handled)."""
    if detail:
        log.error("%s\n%s", message, detail.rstrip())
    else:
        log.error("%s", message, exc_info=True)
