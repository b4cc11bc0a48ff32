"""Hashes of what a registered model or an exported graph is built from: the package's code, and files with a config."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

PACKAGE_DIR = Path(__file__).resolve().parent


def package_code_hash(package_dir: Path = PACKAGE_DIR) -> str:
    """SHA-256 of the package's ``.py`` files (their paths inside it and bytes): the code a loaded model
    runs. ``potential-field==0.1.0`` names every version of the code; this names the one in use."""
    digest = hashlib.sha256()
    for path in sorted(package_dir.rglob("*.py")):
        digest.update(f"\0{path.relative_to(package_dir).as_posix()}\0".encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def content_hash(files: Mapping[str, Path], config: Mapping[str, Any], code_hash: str) -> str:
    """SHA-256 of the files (by their names in the model), the config and the code's hash: equal exactly
    when the model would be. The commit is left out: a commit that changes no code changes no model."""
    digest = hashlib.sha256(json.dumps(config, sort_keys=True).encode())
    digest.update(f"\0code\0{code_hash}".encode())
    for name in sorted(files):
        digest.update(f"\0{name}\0".encode())
        with files[name].open("rb") as handle:
            for block in iter(lambda: handle.read(1 << 20), b""):
                digest.update(block)
    return digest.hexdigest()
