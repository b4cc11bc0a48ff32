"""What one process for a fold's five networks saves (stage `train@<fold>`): the five stage-wise
networks trained by `pipeline.train --fold F` in one Python process, or by five processes
(`pipeline.train --fold F --net N`: one DVC stage per network until 2026-12-22), in a scratch folder
beside the repository's data, against the committed forced run.

    PATH=.venv/bin:$PATH .venv/bin/python benchmarks/fold_in_one_process.py --fold zara1 --workdir /tmp/fold [--separate]

--separate runs the five processes (without DVC's own time between them): the baseline on the same
machine at the same time.

Needs the pipeline's outputs (`dvc repro`) in the repository. The scratch folder gets a link to `data/`,
a copy of `params.yaml` and its own MLflow database; the repository is only read. Prints the wall time
of the whole fold next to the fold's training process seconds in the committed forced run
(`benchmarks/results/repro_memory.json`), and whether every checkpoint and training metrics file
equals the repository's byte for byte (training is deterministic and seeded per network, so a shared
process must not change them).
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--fold", required=True)
    parser.add_argument("--workdir", type=Path, required=True, help="a new or empty scratch folder")
    parser.add_argument("--separate", action="store_true", help="one process per network (the baseline)")
    args = parser.parse_args()
    workdir = args.workdir.resolve()
    if workdir.exists() and any(workdir.iterdir()):
        sys.exit(f"error: --workdir {workdir}: not empty")
    workdir.mkdir(parents=True, exist_ok=True)
    (workdir / "data").symlink_to(REPO / "data")
    shutil.copy(REPO / "params.yaml", workdir / "params.yaml")
    os.chdir(workdir)
    os.environ["MLFLOW_TRACKING_URI"] = f"sqlite:///{workdir / 'mlflow.db'}"
    sys.path.insert(0, str(REPO))

    start = time.perf_counter()
    if args.separate:
        from potential_field.models.build import NETWORKS

        env = {**os.environ, "PYTHONPATH": str(REPO)}
        for net in NETWORKS:
            subprocess.run([sys.executable, "-m", "pipeline.train", "--fold", args.fold, "--net", net], check=True, env=env, stdout=subprocess.DEVNULL)
    else:
        from pipeline import train  # imported here: its import is part of the cost

        train.main(["--fold", args.fold])
    wall = time.perf_counter() - start

    committed = json.loads((REPO / "benchmarks/results/repro_memory.json").read_text())["stages"][f"pipeline.train --fold {args.fold}"]["seconds"]
    produced = sorted([*Path("models").rglob("*.ckpt"), *Path("metrics/train").rglob("*.json")])  # relative to workdir, the cwd
    identical = [p for p in produced if p.read_bytes() == (REPO / p).read_bytes()]
    print(json.dumps({"fold": args.fold, "processes": 5 if args.separate else 1, "seconds": round(wall, 1), "committed_run_seconds": round(committed, 1),
                      "files": len(produced), "byte_identical": len(identical),
                      "differing": [str(p) for p in produced if p not in identical]}))  # fmt: skip


if __name__ == "__main__":
    main()
