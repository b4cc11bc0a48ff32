"""The fixed cost of one DVC stage, apart from its own work: starting the stage's Python process, and
DVC rewriting `dvc.lock` after it.

    .venv/bin/python benchmarks/stage_overhead.py [--repeat 3]

1. For each stage entry point (``pipeline.<stage>``), the wall time of a fresh ``python -c "import
   pipeline.<stage>"``, and of the libraries behind it (torch, lightning, mlflow and MLflow's SQL
   store, which a training stage opens before its first logged number). Median of ``--repeat`` runs.
2. DVC's own update of the lock file after each stage, through DVC's serializer on the committed
   ``dvc.lock``: the plain parse, the round-trip parse ``modify_yaml`` makes (it keeps comments and
   order), and the dump. The round trip reads the whole file, so its cost grows with the number of
   stages and of their declared dependencies, not with the stage that ran.

One JSON line per measurement. Nothing is written.
"""

from __future__ import annotations

import argparse
import io
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

ENTRY_POINTS = ("ingest", "windows", "label", "neighbours", "patches", "figures", "train", "finetune", "evaluate", "transfer",
                "fields_report", "report")  # fmt: skip
LIBRARIES = {
    "torch": "import torch",
    "lightning": "import lightning",
    "mlflow": "import mlflow",
    "mlflow_sql_store": "import mlflow.store.tracking.sqlalchemy_store",
}


def fresh_import_seconds(statement: str, repeat: int) -> float:
    """Median wall seconds of a new interpreter running ``statement`` (start-up included)."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        subprocess.run([sys.executable, "-c", statement], check=True, capture_output=True)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def lock_update_seconds(lock: Path, repeat: int) -> dict[str, float]:
    """Median seconds of DVC's plain parse, round-trip parse and dump of ``lock``."""
    from dvc.utils.serialize._yaml import _dump, parse_yaml, parse_yaml_for_update

    text = lock.read_text()
    timed: dict[str, list[float]] = {"parse": [], "round_trip_parse": [], "dump": []}
    for _ in range(repeat):
        start = time.perf_counter()
        parse_yaml(text, str(lock))
        timed["parse"].append(time.perf_counter() - start)
        start = time.perf_counter()
        data = parse_yaml_for_update(text, str(lock))
        timed["round_trip_parse"].append(time.perf_counter() - start)
        start = time.perf_counter()
        _dump(data, io.StringIO())
        timed["dump"].append(time.perf_counter() - start)
    return {name: round(statistics.median(values), 2) for name, values in timed.items()}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--lock", type=Path, default=Path("dvc.lock"))
    args = parser.parse_args(argv)
    print(json.dumps({"what": "python_start", "seconds": round(fresh_import_seconds("pass", args.repeat), 2)}))
    for name, statement in LIBRARIES.items():
        print(json.dumps({"what": f"import {name}", "seconds": round(fresh_import_seconds(statement, args.repeat), 2)}))
    for stage in ENTRY_POINTS:
        seconds = fresh_import_seconds(f"import pipeline.{stage}", args.repeat)
        print(json.dumps({"what": f"import pipeline.{stage}", "seconds": round(seconds, 2)}))
    size = args.lock.stat().st_size
    print(json.dumps({"what": "dvc.lock update", "bytes": size, **lock_update_seconds(args.lock, args.repeat)}))


if __name__ == "__main__":
    main()
