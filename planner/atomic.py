"""Output files written whole or not at all: the one writer of every file antlink makes (scene
files and ROS maps from ``antlink convert`` / ``scenes new``, path files from ``Result.save``
and ``antlink solve --path-out``).

Standard library only (no numpy), so the command line can use it before loading the planner.
"""

from __future__ import annotations

import functools
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path

__all__ = ["write_files"]


def write_files(files: Mapping[Path, bytes]) -> None:
    """Write each file whole or not at all: into a temporary file beside it, flushed to
    disk, then renamed over the target (so a full disk or a crash never leaves a truncated
    file); only once every temporary file is written are they renamed. A target that is not
    a regular file (``/dev/stdout``, a FIFO, ``/dev/full``) is written in place, and a
    symbolic link's target (every link in the path resolved) is replaced, not the link. A
    replaced file keeps its permissions; a new one gets 0666 minus the umask, as ``open``
    would make it.

    Raises:
        OSError: the first file that cannot be written (its ``filename`` is the target as
            given, not the temporary file or the link's target).
    """
    done: list[tuple[str, Path]] = []
    try:
        for target, data in files.items():
            real = Path(os.path.realpath(target))
            if real.exists() and not real.is_file():
                _write_in_place(target, data)
                continue
            try:
                fd, tmp = tempfile.mkstemp(prefix=f".{real.name}.", suffix=".tmp",
                                           dir=real.parent)
            except OSError as exc:
                raise _named(exc, target) from None
            done.append((tmp, real))
            try:
                with os.fdopen(fd, "wb") as f:
                    os.fchmod(f.fileno(), _mode(real))
                    f.write(data)
                    f.flush()
                    os.fsync(f.fileno())
            except OSError as exc:
                raise _named(exc, target) from None
        for tmp, real in done:
            os.replace(tmp, real)
        done = []
    finally:
        for tmp, _ in done:
            try:
                os.unlink(tmp)
            except OSError:
                pass


def _mode(real: Path) -> int:
    """The permissions of the file being replaced, else what ``open`` would have made
    (mkstemp makes 0600)."""
    try:
        return real.stat().st_mode & 0o7777
    except OSError:
        return 0o666 & ~_umask()


@functools.cache
def _umask() -> int:
    """The process's umask (read once: setting it to read it is not thread-safe)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _write_in_place(target: Path, data: bytes) -> None:
    try:
        with open(target, "wb") as f:
            f.write(data)
            f.flush()
    except OSError as exc:
        raise _named(exc, target) from None


def _named(exc: OSError, target: Path) -> OSError:
    """The same error (OSError picks the subclass by errno), naming the file the caller gave."""
    return OSError(exc.errno, exc.strerror or str(exc), os.fspath(target))
