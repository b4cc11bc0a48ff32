"""Atomic output writing: a killed stage never leaves a half-written file behind.

Every output is written to a temporary sibling ``.<name>.<random>.tmp`` and renamed onto its path
only when complete. A SIGKILL leaves the temporary behind; the next write of the same output removes
it (one stage owns each output, so no other writer can be using it). A full disk becomes one
``OutputError`` naming the output, and the temporary is removed; so does a place that cannot be
written (a read-only folder or file system, a folder where the output file goes), found before any
work, when the temporary is made.
"""

from __future__ import annotations

import errno
import glob
import json
import os
import shutil
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from potential_field.errors import DISK_FULL, OutputError


def remove_stale_temporaries(target: Path) -> None:
    """Delete what killed writers of ``target`` left: ``.<name>.*.tmp`` files or folders beside it."""
    for stale in target.parent.glob(f".{glob.escape(target.name)}.*.tmp"):
        if stale.is_dir() and not stale.is_symlink():
            shutil.rmtree(stale, ignore_errors=True)
        else:
            stale.unlink(missing_ok=True)


@contextmanager
def disk_full_as_output_error(target: Path) -> Iterator[None]:
    """Turn ENOSPC/EDQUOT raised inside the block into one ``OutputError`` naming ``target``.

    An ``OutputError`` of a file inside ``target``'s temporary folder is renamed to ``target`` too,
    so the user sees the output DVC knows, not a temporary path. Other errors pass: the block may
    read inputs, whose errors are not the output's.
    """
    try:
        yield
    except OutputError as exc:
        raise OutputError(target, exc.reason) from None
    except OSError as exc:
        if exc.errno not in DISK_FULL:
            raise
        raise OutputError.of(target, exc) from None


@contextmanager
def writing(target: Path) -> Iterator[None]:
    """Every ``OSError`` of the block (the writers' own steps: folders, temporaries, the rename) as one
    `OutputError` naming ``target``."""
    try:
        yield
    except OSError as exc:
        raise OutputError.of(target, exc) from None


def claim_temporary(target: Path, folder: bool = False, created: list[Path] | None = None) -> Path:
    """A fresh temporary beside ``target`` (a file with the usual permissions of a new one, or with
    ``folder`` a folder), after the folders above it are made (each one made is appended to ``created``)
    and the temporaries of killed writers are removed. Made before any work, so an unwritable place
    fails first, as one `OutputError`; so does a folder where the output file goes, or a file where
    the output folder goes."""
    with writing(target):
        if target.is_dir() != folder and target.exists() and not target.is_symlink():
            code = errno.ENOTDIR if folder else errno.EISDIR
            raise OSError(code, os.strerror(code))
        for parent in reversed([p for p in [target.parent, *target.parent.parents] if not p.exists()]):
            with suppress(FileExistsError):  # made meanwhile by another writer: not one of ours to remove
                parent.mkdir()
                if created is not None:
                    created.append(parent)
        remove_stale_temporaries(target)
        if folder:
            return Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent))
        fd, name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
        os.close(fd)
        umask = os.umask(0)
        os.umask(umask)
        Path(name).chmod(0o666 & ~umask)  # mkstemp makes 0600; outputs get the usual permissions
        return Path(name)


@contextmanager
def atomic_path(target: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``target``; rename it onto ``target`` only on success."""
    target = Path(target)
    with disk_full_as_output_error(target):
        tmp = claim_temporary(target)
        try:
            yield tmp
            with writing(target):
                os.replace(tmp, target)
        finally:
            tmp.unlink(missing_ok=True)


@contextmanager
def atomic_paths(targets: Sequence[str | os.PathLike[str]]) -> Iterator[list[Path]]:
    """All or none of several outputs: a temporary file beside each target, created on entry (so an
    unwritable place fails before any work); every one is renamed onto its target only when the block
    succeeds. On failure the temporaries and the folders created for them are removed.
    """
    targets = [Path(target) for target in targets]
    temporaries: list[Path] = []
    created: list[Path] = []
    try:
        for target in targets:
            temporaries.append(claim_temporary(target, created=created))
        yield list(temporaries)  # the caller writes each (inside disk_full_as_output_error(target))
        for tmp, target in zip(temporaries, targets, strict=True):
            with writing(target):
                os.replace(tmp, target)
        created.clear()
    finally:
        for tmp in temporaries:
            tmp.unlink(missing_ok=True)
        for folder in reversed(created):
            with suppress(OSError):
                folder.rmdir()


def write_parquet_file(table: pa.Table, path: str | os.PathLike[str], metadata: Mapping[bytes, bytes] | None = None) -> None:
    """Write ``table`` to ``path`` as it is (no rename), without timestamps or pandas metadata; the
    schema metadata is ``metadata`` alone (none by default)."""
    pq.write_table(table.replace_schema_metadata(dict(metadata) if metadata else None), path, compression="zstd")


def write_parquet(table: pa.Table, target: str | os.PathLike[str], metadata: Mapping[bytes, bytes] | None = None) -> None:
    """Write ``table`` atomically, without timestamps or pandas metadata (same rows -> same bytes);
    ``metadata``: the schema metadata to store, if any."""
    with atomic_path(target) as tmp:
        write_parquet_file(table, tmp, metadata)


def json_text(obj: Any, sort_keys: bool = True) -> str:
    """``obj`` as the indented JSON text the stages write (keys sorted unless the caller's order is meaningful)."""
    return json.dumps(obj, indent=2, sort_keys=sort_keys) + "\n"


def write_json(obj: Any, target: str | os.PathLike[str], sort_keys: bool = True) -> None:
    """Write ``obj`` atomically as `json_text`."""
    with atomic_path(target) as tmp:
        tmp.write_text(json_text(obj, sort_keys))


def write_text(text: str, target: str | os.PathLike[str]) -> None:
    """Write ``text`` atomically."""
    with atomic_path(target) as tmp:
        tmp.write_text(text)


@contextmanager
def atomic_directory(target: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a fresh temporary directory beside ``target``; it replaces ``target`` only on success."""
    target = Path(target)
    with disk_full_as_output_error(target):
        tmp = claim_temporary(target, folder=True)
        try:
            yield tmp
            with writing(target):
                tmp.chmod(0o755)
                if target.exists():
                    shutil.rmtree(target)
                os.replace(tmp, target)
        finally:
            if tmp.exists():
                shutil.rmtree(tmp)
