"""The hash of the package's code: what a registered model or an exported graph was built from."""

from __future__ import annotations

import hashlib
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent


def package_code_hash(package_dir: Path = PACKAGE_DIR) -> str:
    """SHA-256 of the package's ``.py`` files (their paths inside it and bytes): the code a loaded model
    runs. ``potential-field==0.1.0`` names every version of the code; this names the one in use."""
    digest = hashlib.sha256()
    for path in sorted(package_dir.rglob("*.py")):
        digest.update(f"\0{path.relative_to(package_dir).as_posix()}\0".encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()
