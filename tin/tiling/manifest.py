"""The resume manifest of a tiled run: which jobs finished, for which inputs and config.

A manifest is a JSON-lines file next to the outputs. Its first line, the header, holds
the tin version, every input's ``(path, size in bytes, mtime in ns)`` and the sha256 of the
canonical JSON of the run's configuration (keys sorted, no spaces, UTF-8). Every later line
is one finished job, ``{"key": ..., "meta": {...}}``, appended, flushed and fsynced as the
job finishes, so a run killed at any moment leaves a valid prefix; a torn last line (the
kill came mid-write) is ignored and cut off when the file is opened again.

A re-run opens the manifest with its own inputs and config. When they match the header,
:meth:`Manifest.is_done` says which jobs can be skipped (their outputs are already
written); when anything differs (an input touched, resized, added or removed, another
config, another tin version) the old file is discarded and the run starts fresh::

    manifest = Manifest.open(out_dir / "run.manifest", inputs=stats, config=config)
    todo = [job for job in jobs if not manifest.is_done(job.key)]
    run_jobs(task, todo, on_result=manifest.record)
    ...
    manifest.remove()   # when the final outputs are in place

Only the parent process writes the manifest, in completion order.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path, PurePath
from types import TracebackType
from typing import IO, Any

from tin._version import __version__

__all__ = ["Manifest", "config_digest"]

_FORMAT = "tin-manifest/1"


def _json_default(value: Any) -> Any:
    """JSON for the few non-JSON values a config may hold (paths, sets, numpy scalars)."""
    if isinstance(value, PurePath):
        return str(value)
    if isinstance(value, (set, frozenset)):
        return sorted(value, key=repr)
    if hasattr(value, "item") and callable(value.item):  # numpy scalar -> Python number
        return value.item()
    raise TypeError(f"a {type(value).__name__} cannot go into the manifest: {value!r}")


def _canonical(value: Any) -> str:
    return json.dumps(
        value, sort_keys=True, separators=(",", ":"), ensure_ascii=False, default=_json_default
    )


def config_digest(config: Mapping[str, Any]) -> str:
    """The sha256 (hex) of the canonical JSON of ``config``: equal configs, equal digests,
    whatever the order of their keys."""
    return hashlib.sha256(_canonical(config).encode("utf-8")).hexdigest()


def _header(inputs: Sequence[tuple[str, int, int]], config: Mapping[str, Any]) -> dict[str, Any]:
    return {
        "format": _FORMAT,
        "tin": __version__,
        "inputs": [[str(path), int(size), int(mtime_ns)] for path, size, mtime_ns in inputs],
        "config_sha256": config_digest(config),
    }


def _read_records(path: Path, header: dict[str, Any]) -> tuple[dict[str, Any], int] | None:
    """The finished jobs in ``path`` and the byte length of its valid prefix, or None when
    the file is missing, unreadable or made for another header."""
    try:
        data = path.read_bytes()
    except OSError:
        return None
    records: dict[str, Any] = {}
    valid = 0
    for number, line in enumerate(data.splitlines(keepends=True)):
        if not line.endswith(b"\n"):
            break  # torn last line
        try:
            entry = json.loads(line)
        except ValueError:
            break
        if number == 0:
            if entry != header:
                return None
        elif isinstance(entry, dict) and isinstance(entry.get("key"), str) and "meta" in entry:
            records[entry["key"]] = entry["meta"]
        else:
            break
        valid += len(line)
    return (records, valid) if valid else None


def _fsync_folder(folder: Path) -> None:
    """Make a new directory entry durable (no-op where folders cannot be opened)."""
    try:
        descriptor = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(descriptor)
    except OSError:
        pass
    finally:
        os.close(descriptor)


class Manifest:
    """A run's record of finished jobs (see the module docstring). Use :meth:`open`."""

    def __init__(self, path: Path, records: dict[str, Any], stream: IO[str]) -> None:
        self.path = path
        self._records = records
        self._stream: IO[str] | None = stream

    @classmethod
    def open(
        cls,
        path: Path,
        *,
        inputs: Sequence[tuple[str, int, int]],
        config: Mapping[str, Any],
    ) -> Manifest:
        """Resume the manifest at ``path`` if it was made for these ``inputs`` (``(path,
        size in bytes, st_mtime_ns)`` each, in the run's order) and this ``config``, else
        start a fresh one there (an old file is replaced).

        Paths are compared as text: give them resolved (absolute) so that a re-run from
        another folder still matches. ``config`` must be JSON-able (paths, sets and numpy
        scalars are converted); anything else raises :class:`TypeError`."""
        path = Path(path)
        header = _header(inputs, config)
        found = _read_records(path, header)
        if found is not None:
            records, valid = found
            with open(path, "r+b") as stream:  # cut a torn or stray tail off
                stream.truncate(valid)
                os.fsync(stream.fileno())
            return cls(path, records, open(path, "a", encoding="utf-8"))
        partial = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        try:
            with open(partial, "w", encoding="utf-8") as stream:
                stream.write(_canonical(header) + "\n")
                stream.flush()
                os.fsync(stream.fileno())
            os.replace(partial, path)
        finally:
            partial.unlink(missing_ok=True)
        _fsync_folder(path.parent)
        return cls(path, {}, open(path, "a", encoding="utf-8"))

    @property
    def done_keys(self) -> frozenset[str]:
        """The keys of every job recorded as finished."""
        return frozenset(self._records)

    def is_done(self, key: str) -> bool:
        return key in self._records

    def meta(self, key: str) -> Any:
        """What :meth:`record` stored for ``key`` (after a JSON round trip)."""
        return self._records[key]

    def record(self, key: str, meta: Mapping[str, Any]) -> None:
        """Record job ``key`` as finished, with ``meta`` (JSON-able); durable on return."""
        if self._stream is None:
            raise ValueError(f"the manifest {str(self.path)!r} is closed")
        line = _canonical({"key": key, "meta": meta})
        self._stream.write(line + "\n")
        self._stream.flush()
        os.fsync(self._stream.fileno())
        self._records[key] = json.loads(line)["meta"]

    def close(self) -> None:
        if self._stream is not None:
            self._stream.close()
            self._stream = None

    def remove(self) -> None:
        """Close and delete the file (once the run's final outputs are in place)."""
        self.close()
        self.path.unlink(missing_ok=True)

    def __enter__(self) -> Manifest:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        trace: TracebackType | None,
    ) -> None:
        self.close()
