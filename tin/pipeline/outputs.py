"""All-or-nothing outputs: files are written to temporary names and renamed at the end.

:class:`OutputStaging` hands out a temporary path next to each final output (same folder,
so the rename is atomic; same suffix, so writers pick the right format). ``commit``
renames them all once every stage has succeeded; ``discard`` deletes them, and any
folder the run created, after a failure or Ctrl-C. Outputs of earlier runs are only
ever replaced by ``commit``. An output that is a symbolic link is written *through*: the
temporary file sits beside the link's target and replaces the target, so the link stays
a link (read-only outputs are refused earlier, by validation, unless ``overwrite``).
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
import uuid
from collections.abc import Iterator
from pathlib import Path

__all__ = ["OutputStaging"]


class OutputStaging:
    """The temporary files of one run's outputs, renamed into place together by ``commit``."""

    def __init__(self) -> None:
        self._staged: dict[Path, Path] = {}  # final -> temporary
        self._targets: dict[Path, Path] = {}  # final -> the file it replaces (links resolved)
        self._made_dirs: list[Path] = []

    @property
    def staged(self) -> dict[Path, Path]:
        return dict(self._staged)

    def temp_path(self, final: str | os.PathLike[str]) -> Path:
        """A fresh temporary path for ``final`` (its folder is created if needed); beside
        the link's target when ``final`` is a symbolic link."""
        final = Path(final)
        if final in self._staged:
            raise ValueError(f"{final} is already being written by this run")
        target = Path(os.path.realpath(final)) if final.is_symlink() else final
        self._make_folder(target.parent)
        tmp = target.with_name(f".{target.stem}.tin-{uuid.uuid4().hex[:10]}{target.suffix}")
        self._staged[final] = tmp
        self._targets[final] = target
        return tmp

    def _make_folder(self, folder: Path) -> None:
        missing = []
        while not folder.exists():
            missing.append(folder)
            folder = folder.parent
        for path in reversed(missing):
            path.mkdir()
            self._made_dirs.append(path)

    def commit(self) -> list[Path]:
        """Rename every temporary file to its final name; Ctrl-C waits until this is done."""
        with _sigint_deferred():
            for final, tmp in self._staged.items():
                if not tmp.exists():
                    raise FileNotFoundError(f"{final}: the writer produced no file")
            for final, tmp in self._staged.items():
                os.replace(tmp, self._targets[final])
        done = list(self._staged)
        self._staged.clear()
        self._targets.clear()
        self._made_dirs.clear()
        return done

    def discard(self) -> None:
        """Delete the temporary files and the folders this run created (if left empty)."""
        for tmp in self._staged.values():
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()
            # writers that stage their own temporary file next to ours (".name.<hex>.tmp")
            for stray in tmp.parent.glob(f".{tmp.name}.*.tmp") if tmp.parent.is_dir() else ():
                with contextlib.suppress(FileNotFoundError):
                    stray.unlink()
        self._staged.clear()
        self._targets.clear()
        for folder in reversed(self._made_dirs):
            with contextlib.suppress(OSError):
                folder.rmdir()
        self._made_dirs.clear()


@contextlib.contextmanager
def _sigint_deferred() -> Iterator[None]:
    """Hold back SIGINT while the block runs (main thread only); the renames are quick."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: caught.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
