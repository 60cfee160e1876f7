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
import glob
import os
import shutil
import signal
import stat
import threading
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from tin._files import link_target, make_folders, output_parts, remove_empty_folders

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
        target = link_target(final)
        self._make_folder(target.parent)
        tmp = target.with_name(f".{target.stem}.tin-{uuid.uuid4().hex[:10]}{target.suffix}")
        self._staged[final] = tmp
        self._targets[final] = target
        return tmp

    def _make_folder(self, folder: Path) -> None:
        self._made_dirs += make_folders(folder)

    def commit(self) -> list[Path]:
        """Rename every temporary file over its target: all of them, or none.

        Ctrl-C is held back meanwhile. One that arrived is honoured at the end: the
        targets are first put back as they were (each earlier output was kept as a hard
        link, or a copy, until all renames were done), then ``KeyboardInterrupt`` is
        raised, so an interrupted run leaves neither a new output nor a changed old one.
        """
        with _sigint_deferred() as pending:
            for final, tmp in self._staged.items():
                if not tmp.exists():
                    raise FileNotFoundError(f"{final}: the writer produced no file")
            # a Shapefile is several files: each part replaces its own, and an earlier
            # part the new one lacks (a .prj) is removed, all undone together on failure
            moves = [
                (new, old)
                for final, tmp in self._staged.items()
                for new, old in zip(
                    output_parts(tmp), output_parts(self._targets[final]), strict=True
                )
                if new == tmp or new.exists() or old.exists()
            ]
            if pending.honoured:
                raise KeyboardInterrupt
            backups: dict[Path, Path | None] = {}
            try:
                for new, target in moves:
                    backups[target] = _keep_old(target)
                    if new.exists():
                        _keep_mode(new, target)
                        os.replace(new, target)
                    elif target.exists():
                        target.unlink()
                if pending.honoured:
                    raise KeyboardInterrupt
            except BaseException:
                _put_back(backups)
                raise
            for backup in backups.values():
                if backup is not None:
                    backup.unlink()
        done = list(self._staged)
        self._staged.clear()
        self._targets.clear()
        self._made_dirs.clear()
        return done

    def discard(self) -> None:
        """Delete the temporary files and the folders this run created (if left empty);
        a Ctrl-C meanwhile waits until this is done."""
        with _sigint_deferred():
            self._discard()

    def _discard(self) -> None:
        for tmp in self._staged.values():
            for part in output_parts(tmp):  # a Shapefile's sidecars too
                with contextlib.suppress(FileNotFoundError):
                    part.unlink()
            # what writers stage next to ours (tin._files.atomic_output's
            # ".name.<hex>.tmp.gpkg", GeoTIFF's ".name.<hex>.gtiff.tmp", their sidecars)
            strays = glob.escape(f".{tmp.name}.") + "*"
            for stray in tmp.parent.glob(strays) if tmp.parent.is_dir() else ():
                with contextlib.suppress(FileNotFoundError):
                    stray.unlink()
        self._staged.clear()
        self._targets.clear()
        remove_empty_folders(self._made_dirs)
        self._made_dirs.clear()


def _keep_old(target: Path) -> Path | None:
    """A hard link (or, where links are not possible, a copy) of ``target`` beside it,
    to put back if the commit is interrupted; ``None`` when there is no earlier file."""
    if not target.exists():
        return None
    backup = target.with_name(f".{target.name}.tin-old-{uuid.uuid4().hex[:10]}")
    try:
        os.link(target, backup)
    except OSError:
        shutil.copy2(target, backup)
    return backup


def _keep_mode(tmp: Path, target: Path) -> None:
    """Give the new file the permissions of the one it replaces (``overwrite`` of a
    read-only output leaves it read-only)."""
    try:
        mode = stat.S_IMODE(os.stat(target).st_mode)
    except FileNotFoundError:
        return
    os.chmod(tmp, mode)


def _put_back(backups: dict[Path, Path | None]) -> None:
    """Undo a partial commit: earlier files back in place, new files with none removed."""
    for target, backup in backups.items():
        if backup is not None:
            os.replace(backup, target)
        else:
            with contextlib.suppress(FileNotFoundError):
                target.unlink()


class _Pending:
    """The SIGINTs caught while deferred, and the handler that will get them."""

    def __init__(self, previous: Any) -> None:
        self.previous = previous
        self.caught: list[int] = []

    @property
    def honoured(self) -> bool:
        """A SIGINT came and will not be ignored (the previous handler is not SIG_IGN)."""
        return bool(self.caught) and self.previous is not signal.SIG_IGN


@contextlib.contextmanager
def _sigint_deferred() -> Iterator[_Pending]:
    """Hold back SIGINT while the block runs (main thread only), then hand one that came
    to the previous handler (Python's, and the command line's, raise
    ``KeyboardInterrupt``). The blocks are quick: renames and deletions."""
    if threading.current_thread() is not threading.main_thread():
        yield _Pending(signal.SIG_IGN)
        return
    pending = _Pending(signal.getsignal(signal.SIGINT))
    signal.signal(signal.SIGINT, lambda signum, frame: pending.caught.append(signum))
    try:
        yield pending
    finally:
        signal.signal(signal.SIGINT, pending.previous)
        if pending.caught:  # delivered even while an exception leaves the block
            if callable(pending.previous):
                pending.previous(signal.SIGINT, None)
            elif pending.previous == signal.SIG_DFL:
                signal.raise_signal(signal.SIGINT)
