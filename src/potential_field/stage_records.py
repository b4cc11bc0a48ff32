"""Per-stage cost record (rows, bytes written, seconds, peak memory) -> ``records/stages/<stage>.json``.

A record, neither a DVC metric nor a DVC output: its timings differ on every run, so ``dvc exp show`` and
``dvc metrics diff`` would lead with them, and as an output it would change ``dvc.lock`` on every rerun of
byte-identical models. The stage writes it into git-tracked ``records/`` (creating the folder if absent).
"""

from __future__ import annotations

import resource
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from potential_field.data.atomic import write_json


def path_bytes(path: Path) -> int:
    """Bytes of a file, or of every file under a folder."""
    if path.is_dir():
        return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())
    return path.stat().st_size if path.exists() else 0


@contextmanager
def measured(stage: str, outputs: list[Path], records_dir: Path = Path("records/stages")) -> Iterator[dict[str, int]]:
    """Time the block; the caller puts counts (e.g. ``rows``) into the yielded dict."""
    counts: dict[str, int] = {}
    start = time.perf_counter()
    yield counts
    record = {
        **counts,
        "bytes": sum(path_bytes(p) for p in outputs),
        "seconds": round(time.perf_counter() - start, 2),
        "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
    }
    write_json(record, records_dir / f"{stage}.json")
