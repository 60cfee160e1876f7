"""One run at a time in a work folder: an OS file lock that a dead process releases.

A tiled run holds ``<work folder>/lock`` with :func:`fcntl.flock` from before it touches
the store or the manifest until its work folder is removed (or the run fails). A second
run onto the same work folder (the same output, or the same ``work_dir``) is refused
with :class:`WorkFolderBusy`, which names the holder (pid and host, written into the
file by the run that holds it). The kernel drops the lock when its holder dies, however
it dies (SIGKILL, out of memory), so a stale lock never blocks a re-run.

On systems without ``fcntl`` (Windows) the lock is a no-op.
"""

from __future__ import annotations

import os
import socket
import weakref
from pathlib import Path

from tin.errors import ConfigError, Problem

__all__ = ["WorkFolderBusy", "WorkLock"]

LOCK_NAME = "lock"


class WorkFolderBusy(ConfigError):
    """Another run holds the work folder (exit code 2 on the command line)."""

    def __init__(self, folder: Path, holder: str) -> None:
        self.folder = Path(folder)
        self.holder = holder
        message = (
            f"another tin run ({holder}) is using this work folder for the same output; "
            "wait for it to finish, or write elsewhere (another output or work_dir)"
        )
        super().__init__([Problem(str(folder), None, None, message)])

    def __reduce__(self) -> tuple[type, tuple[Path, str]]:
        return (type(self), (self.folder, self.holder))


def _close(fd: int) -> None:
    try:
        os.close(fd)
    except OSError:
        pass


class WorkLock:
    """The lock of one work folder, held from :meth:`acquire` to :meth:`release` (or
    until the object is collected, or the process ends)."""

    def __init__(self, folder: Path, fd: int | None) -> None:
        self.folder = folder
        self._fd = fd
        self._finalizer = weakref.finalize(self, _close, fd) if fd is not None else None

    @classmethod
    def acquire(cls, folder: Path) -> WorkLock:
        """Create ``folder`` if needed and lock it; raises :class:`WorkFolderBusy` at once
        when another process holds it."""
        folder = Path(folder)
        try:
            import fcntl
        except ImportError:  # pragma: no cover - Windows
            folder.mkdir(parents=True, exist_ok=True)
            return cls(folder, None)
        path = folder / LOCK_NAME
        while True:
            folder.mkdir(parents=True, exist_ok=True)
            try:
                fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
            except FileNotFoundError:  # the folder was removed meanwhile: again
                continue
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = _holder(fd)
                _close(fd)
                raise WorkFolderBusy(folder, holder) from None
            if _same_file(fd, path):
                break
            _close(fd)  # the holder removed the folder before we got the lock: again
        os.ftruncate(fd, 0)
        os.write(fd, f"pid {os.getpid()} on {socket.gethostname()}\n".encode())
        return cls(folder, fd)

    def release(self) -> None:
        """Let go of the lock (safe more than once)."""
        if self._finalizer is not None:
            self._finalizer()


def _holder(fd: int) -> str:
    """What the holder wrote into the lock file ("pid 123 on host"), if anything yet."""
    try:
        text = os.pread(fd, 200, 0).decode("utf-8", "replace").strip()
    except OSError:
        text = ""
    return text or "pid unknown"


def _same_file(fd: int, path: Path) -> bool:
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return False
    mine = os.fstat(fd)
    return (st.st_dev, st.st_ino) == (mine.st_dev, mine.st_ino)
