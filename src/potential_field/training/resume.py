"""What a training checkpoint was made from, so that a rerun resumes it only when nothing changed.

A killed run leaves ``last.ckpt`` in its resume folder. Resuming it after a change of the config (a
new ``train.common.lr``: Lightning would restore the old optimizer and learning rate) or of the input
data (new labels, new upstream networks) would train a model that ``dvc.lock`` does not describe. So
a key file beside the folder (``<resume_dir>.key.json``: outside it, where Lightning would warn of a
non-empty checkpoint folder) holds the network's settings and the content hashes of every file it
reads; a checkpoint is resumed only under an equal key, and only when every checkpoint in the folder
reads weights-only (``torch.load(weights_only=True)``, as the training then reads them): a file planted
or damaged there is never unpickled as code, and the run starts again instead.
"""

from __future__ import annotations

import functools
import hashlib
import json
import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch

from potential_field.data.atomic import write_json, writing

CHECKPOINT = "last.ckpt"


def key_path(resume_dir: Path) -> Path:
    """Where the key of ``resume_dir``'s checkpoints is stored: ``<resume_dir>.key.json``."""
    return resume_dir.with_name(f"{resume_dir.name}.key.json")


def file_sha256(path: Path) -> str:
    """SHA-256 of a file's bytes, hashed once per process for each version of the file (a fold's
    networks run in one process and read the same fields, patches and neighbours: about 580 MB a run
    on ETH/UCY), since the version is named by the file's identity, size and modification time."""
    stat = path.stat()
    return _sha256_of_version(path.resolve(), stat.st_dev, stat.st_ino, stat.st_size, stat.st_mtime_ns)


@functools.cache
def _sha256_of_version(path: Path, device: int, inode: int, size: int, mtime_ns: int) -> str:
    """SHA-256 of one version of a file (read in chunks: shards may be large)."""
    with path.open("rb") as file:
        return hashlib.file_digest(file, "sha256").hexdigest()


def content_hashes(path: Path) -> dict[str, str]:
    """SHA-256 of a file, or of every file under a folder by its path inside it (sorted, so the
    key does not depend on the folder's location or listing order)."""
    if path.is_file():
        return {".": file_sha256(path)}
    return {file.relative_to(path).as_posix(): file_sha256(file) for file in sorted(path.rglob("*")) if file.is_file()}


def resume_key(settings: Mapping[str, Any], inputs: Mapping[str, Path]) -> dict[str, Any]:
    """The key of a run: its ``settings`` (JSON-able config) and the content of each named input
    (a file or folder), normalised through JSON so that it compares equal to a stored key."""
    key = {"settings": settings, "inputs": {name: content_hashes(path) for name, path in sorted(inputs.items())}}
    return json.loads(json.dumps(key, sort_keys=True))


def resumable_checkpoint(resume_dir: Path, key: Mapping[str, Any], run_name: str, writer: bool = True) -> Path | None:
    """``resume_dir/last.ckpt`` when it was made under ``key``; otherwise None, after (``writer``:
    the one process that writes) clearing the stale folder and storing ``key`` for this run's checkpoints.
    A checkpoint without a stored key (a cache older than the key) counts as stale."""
    checkpoint, stored_at = resume_dir / CHECKPOINT, key_path(resume_dir)
    if checkpoint.is_file():
        stored = json.loads(stored_at.read_text()) if stored_at.is_file() else None
        unreadable = _first_unreadable(resume_dir) if stored == key else None
        if stored == key and unreadable is None:
            print(f"resuming {run_name} from {checkpoint}")
            return checkpoint
        print(f"not resuming {run_name}: " + ("its config or input changed since the checkpoint" if unreadable is None
                                              else f"{unreadable} does not read weights-only (damaged or not this run's)"))  # fmt: skip
        if writer:
            with writing(resume_dir):
                shutil.rmtree(resume_dir)
    if writer:
        with writing(resume_dir):  # a read-only .cache: one error line, before any training
            resume_dir.mkdir(parents=True, exist_ok=True)
        write_json(dict(key), stored_at)
    return None


def _first_unreadable(resume_dir: Path) -> Path | None:
    """The first checkpoint of ``resume_dir`` (sorted by name) that ``torch.load`` cannot read weights-only:
    tensors and plain containers, no pickled code; None when all of them read."""
    for path in sorted(resume_dir.glob("*.ckpt")):
        try:
            torch.load(path, map_location="cpu", weights_only=True)
        except Exception:  # a planted pickle (UnpicklingError), a cut-short archive (RuntimeError, EOFError, ...)
            return path
    return None


def remove_resume_state(resume_dir: Path) -> None:
    """A finished run's checkpoints and their key: nothing is left to resume."""
    shutil.rmtree(resume_dir)
    key_path(resume_dir).unlink(missing_ok=True)
