"""Input files as users have them: only regular files are read, and their size is known first.

``open()`` on a FIFO blocks until something writes to it, and ``/dev/zero`` or ``/dev/urandom``
never end; both used to hang a command (and grow its memory) before any check ran.  Every input
the toolkit reads (specs, maps, label and block images, scripted targets, sweep files, .slugsin
files) is first looked at with ``os.stat``, which neither blocks nor reads: it must be a regular
file (a link to one is fine) of at most the reader's byte limit.  :func:`input_problem` says what
is wrong, or None; each reader raises its own error type with that reason (docs: the error
contract).
"""

from __future__ import annotations

import os
import stat

#: the largest input of any kind read whole (a 4096 x 4096 ASCII map with line ends is 16.8 MB)
MAX_INPUT_BYTES = 1 << 30


def input_problem(path: str | os.PathLike, limit: int = MAX_INPUT_BYTES) -> str | None:
    """Why ``path`` cannot be read as an input file (missing, a folder, a FIFO, a device, a
    socket, over ``limit`` bytes), or None when it can."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return "not found"
    except NotADirectoryError:
        return "not found (a part of the path is not a folder)"
    except OSError as exc:
        return f"cannot read it: {exc.strerror or exc}"
    mode = st.st_mode
    if stat.S_ISDIR(mode):
        return "it is a folder, not a file"
    if stat.S_ISFIFO(mode):
        return "it is a named pipe (FIFO), not a regular file; reading it would wait for a writer"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "it is a device, not a regular file"
    if stat.S_ISSOCK(mode):
        return "it is a socket, not a regular file"
    if not stat.S_ISREG(mode):
        return "not a regular file"
    if st.st_size > limit:
        return f"it has {st.st_size:,} bytes, more than the {limit:,} an input may have"
    return None
