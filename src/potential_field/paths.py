"""Every input path is a readable regular file of a bounded size before anything opens it.

A directory, a dangling symbolic link, a named pipe (FIFO), a device or a file without read
permission would otherwise give a traceback, or hang (a FIFO blocks its reader; ``/dev/zero``
never ends), deep inside whichever library reads it; a file larger than memory would end in a
MemoryError (every reader holds a whole file in memory).
"""

from __future__ import annotations

import errno
import glob
import os
import stat
from pathlib import Path

from potential_field.errors import InputError

MAX_INPUT_BYTES = 2**30
"""The largest input file read (1 GiB): 250 times the largest bundled one (an SDD annotations file, 4 MB).
The readers hold a whole file in memory, and more than it: the text tables (`data.text_table`) peak
at about 28 bytes per byte of file, so a file at this limit already needs about 30 GB."""

_KINDS = (
    (stat.S_ISDIR, "is a directory, not a file"),
    (stat.S_ISFIFO, "is a named pipe (FIFO), not a regular file"),
    (stat.S_ISCHR, "is a character device, not a regular file"),
    (stat.S_ISBLK, "is a block device, not a regular file"),
    (stat.S_ISSOCK, "is a socket, not a regular file"),
)


def readable_file(path: Path, missing: str = "file is missing") -> Path:
    """``path`` itself, checked to be a regular file (through any symbolic links) this process can read.

    ``missing``: the message when nothing is there (callers say what the file is for). Anything
    else wrong is an `InputError` naming the path and what it is instead. The file is opened (and
    closed at once) to prove it is readable: that honours ACLs and read-only mounts as well as the
    mode bits, and never blocks, because only a regular file is opened, with ``O_NONBLOCK``. A file
    larger than `MAX_INPUT_BYTES` is refused before it is read (a sparse file costs no disk, yet would
    fill memory).
    """
    path = Path(path)
    try:
        info = path.stat()
    except FileNotFoundError:
        if path.is_symlink():
            raise InputError(path, f"is a dangling symbolic link (to {os.readlink(path)}, which does not exist)") from None
        raise InputError(path, missing) from None
    except OSError as exc:
        raise InputError(path, _reason(exc)) from None
    for test, reason in _KINDS:
        if test(info.st_mode):
            raise InputError(path, reason)
    if not stat.S_ISREG(info.st_mode):
        raise InputError(path, "is not a regular file")
    if info.st_size > MAX_INPUT_BYTES:
        raise InputError(path, f"is {info.st_size / 2**30:.1f} GiB, larger than the {MAX_INPUT_BYTES / 2**30:g} GiB an input file may be "
                               "(potential_field.paths.MAX_INPUT_BYTES: readers hold a whole file in memory)")  # fmt: skip
    try:
        descriptor = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except OSError as exc:
        raise InputError(path, _reason(exc)) from None
    try:
        if not stat.S_ISREG(os.fstat(descriptor).st_mode):  # replaced since the stat above
            raise InputError(path, "is not a regular file")
    finally:
        os.close(descriptor)
    return path


def read_text(path: Path, missing: str = "file is missing", encoding: str = "utf-8") -> str:
    """The text of the input file ``path`` (`readable_file`); bytes that are not UTF-8 are an error naming
    the line of the first one."""
    try:
        raw = readable_file(path, missing).read_bytes()
    except OSError as exc:
        raise InputError(path, f"cannot read file ({exc.strerror})") from None
    try:
        return raw.decode(encoding)
    except UnicodeDecodeError as exc:
        raise InputError(path, "not UTF-8 text", raw[: exc.start].count(b"\n") + 1) from None


def _reason(exc: OSError) -> str:
    """What an ``OSError`` from stat/open means for the user."""
    if exc.errno in (errno.EACCES, errno.EPERM):
        return "cannot be read (permission denied)"
    if exc.errno == errno.ELOOP:
        return "is a symbolic link loop"
    if exc.errno == errno.ENOTDIR:
        return "cannot be reached (a folder in its path is a file)"
    return f"cannot be read ({exc.strerror or exc})"


def glob_files(root: Path, pattern: str) -> list[Path]:
    """Sorted paths under ``root`` matching ``pattern``, dangling symbolic links included.

    ``Path.glob`` drops a dangling link whose name the pattern spells out (``.../annotations.txt``),
    so a broken file would silently vanish from the data; here it stays, for `readable_file` to report.
    """
    return sorted(Path(root) / match for match in glob.glob(pattern, root_dir=root, include_hidden=True))
