"""Input files as users have them: only regular files are read, and their size is known first.

``open()`` on a FIFO blocks until something writes to it, and ``/dev/zero`` or ``/dev/urandom``
never end; both used to hang a command (and grow its memory) before any check ran.  Every input
the toolkit reads (specs, maps, label and block images, scripted targets, sweep files, .slugsin
files) is first looked at with ``os.stat``, which neither blocks nor reads: it must be a regular
file (a link to one is fine) of at most the reader's byte limit.  :func:`input_problem` says what
is wrong (an :class:`InputProblem`: its kind and a message), or None; each reader raises its own
error type with that message (docs: the error contract).
"""

from __future__ import annotations

import os
import stat
from dataclasses import dataclass

#: the largest input of any kind read whole (a 4096 x 4096 ASCII map with line ends is 16.8 MB)
MAX_INPUT_BYTES = 1 << 30


@dataclass(frozen=True)
class InputProblem:
    """Why a path cannot be read as an input: ``kind`` (one of :data:`KINDS`) for the caller to
    decide on, ``message`` for the user (also the ``str``)."""

    kind: str
    message: str

    def __str__(self) -> str:
        return self.message


#: missing, a folder, unreadable (a name too long, no access), not a regular file, too large
KINDS = ("missing", "folder", "unreadable", "special", "too large")


def input_problem(path: str | os.PathLike, limit: int = MAX_INPUT_BYTES
                  ) -> InputProblem | None:
    """Why ``path`` cannot be read as an input file (missing, a folder, a FIFO, a device, a
    socket, over ``limit`` bytes), or None when it can."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return InputProblem("missing", "not found")
    except NotADirectoryError:
        return InputProblem("missing", "not found (a part of the path is not a folder)")
    except OSError as exc:
        return InputProblem("unreadable", f"cannot read it: {exc.strerror or exc}")
    mode = st.st_mode
    if stat.S_ISDIR(mode):
        return InputProblem("folder", "it is a folder, not a file")
    if stat.S_ISFIFO(mode):
        return InputProblem("special", "it is a named pipe (FIFO), not a regular file; "
                            "reading it would wait for a writer")
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return InputProblem("special", "it is a device, not a regular file")
    if stat.S_ISSOCK(mode):
        return InputProblem("special", "it is a socket, not a regular file")
    if not stat.S_ISREG(mode):
        return InputProblem("special", "not a regular file")
    if st.st_size > limit:
        return InputProblem("too large", f"it has {st.st_size:,} bytes, more than the "
                            f"{limit:,} an input may have")
    return None
