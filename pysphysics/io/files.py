"""Writing the files of a run: atomically, readable by others, and with errors that name the file.

Three properties every writer of a run directory needs, in one place:

- **atomic**: the content goes to a temporary file in the same directory, then ``os.replace``
  renames it over the target, so a reader (ParaView, a restart) sees the old file or the new one,
  never half of one, even after ``kill -9`` or a full disk;
- **normal permissions**: ``tempfile.mkstemp`` creates its file with mode 0600, and a rename keeps
  that mode, which made a shared run unreadable to a colleague or a web server; the temporary file
  gets ``0666 & ~umask`` instead, what ``open()`` would have given the target;
- **errors that name the target**: a ``write()`` that fails with ENOSPC raises an ``OSError``
  without a file name (or with the temporary name); :func:`naming` puts the target's path in it so
  the message a user reads says which file could not be written.
"""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path


def umask() -> int:
    """The process's current umask (read by setting and restoring it)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


@contextmanager
def naming(path, temporary=None):
    """Re-raise an ``OSError`` raised inside the block with ``path`` as its file name when it has
    none or names the ``temporary`` file written for ``path``."""
    try:
        yield
    except OSError as e:
        if e.filename is None or (temporary is not None and str(e.filename) == str(temporary)):
            raise OSError(e.errno, e.strerror or str(e), str(path)) from e
        raise


def atomic_write(path, write, binary: bool = False, fsync: bool = False) -> Path:
    """Write ``path`` atomically: ``write(f)`` fills a temporary file in the same directory, which
    then replaces ``path``. The file gets the permissions ``open()`` would give it (0666 & ~umask);
    ``fsync`` flushes it to the disk before the rename (checkpoints)."""
    path = Path(path)
    tmp = None
    with naming(path):
        fd, tmp = tempfile.mkstemp(prefix="." + path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with naming(path, tmp):
            os.fchmod(fd, 0o666 & ~umask())
            mode = "wb" if binary else "w"
            kwargs = {} if binary else {"encoding": "utf-8", "newline": "\n"}
            with os.fdopen(fd, mode, **kwargs) as f:
                write(f)
                if fsync:
                    f.flush()
                    os.fsync(f.fileno())
            os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return path


def atomic_write_text(path, text: str) -> Path:
    """Write ``text`` to ``path`` so that readers see either the old or the new file, never half."""
    return atomic_write(path, lambda f: f.write(text))


class LineFile:
    """A text file written line by line (a log, a gauge record), flushed after every write so a
    stopped run keeps what it recorded; every OS error names the file."""

    def __init__(self, path, append: bool = False):
        self.path = Path(path)
        with naming(self.path):
            self.file = open(self.path, "a" if append else "w", encoding="utf-8", buffering=1)

    def write(self, text: str):
        with naming(self.path):
            self.file.write(text)

    def writelines(self, lines):
        with naming(self.path):
            self.file.writelines(lines)

    def close(self):
        try:
            self.file.close()
        except OSError:
            pass  # the write that failed was reported already; closing must not mask it
