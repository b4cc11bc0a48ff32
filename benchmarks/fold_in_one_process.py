"""What one process per fold would save: a fold's five stage-wise networks and its fine-tuning trained in
the order of the DAG by the stages' own entry points (`pipeline.train`, `pipeline.finetune`) in one
Python process, in a scratch folder beside the repository's data, against the committed forced run.

    PATH=.venv/bin:$PATH .venv/bin/python benchmarks/fold_in_one_process.py --fold zara1 --workdir /tmp/fold [--separate]

--separate runs the six entry points as six processes instead (`python -m pipeline.<stage>`, what DVC
runs, without DVC's own time between them): the baseline on the same machine at the same time.

Needs the pipeline's outputs (`dvc repro`) in the repository. The scratch folder gets a link to `data/`,
a copy of `params.yaml` and its own MLflow database; the repository is only read. Prints the wall time
of the whole fold next to the six stages' process seconds of the committed forced run
(`benchmarks/results/repro_memory.json`), and
whether every checkpoint and training metrics file equals the repository's byte for byte (training is
deterministic and seeded per network, so a shared process must not change them).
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
    parser.add_argument("--separate", action="store_true", help="one process per stage (the baseline)")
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
    from potential_field.models.build import NETWORKS

    stage_args = [("train", ["--net", net, "--fold", args.fold]) for net in NETWORKS] + [("finetune", ["--fold", args.fold])]
    if args.separate:
        env = {**os.environ, "PYTHONPATH": str(REPO)}
        for stage, argv in stage_args:
            subprocess.run([sys.executable, "-m", f"pipeline.{stage}", *argv], check=True, env=env, stdout=subprocess.DEVNULL)
    else:
        from pipeline import finetune, train  # imported here: their import is part of the cost

        for stage, argv in stage_args:
            {"train": train, "finetune": finetune}[stage].main(argv)
    wall = time.perf_counter() - start

    stages = json.loads((REPO / "benchmarks/results/repro_memory.json").read_text())["stages"]
    separate = sum(s["seconds"] for cmd, s in stages.items() if cmd.startswith(("pipeline.train ", "pipeline.finetune ")) and cmd.endswith(f"--fold {args.fold}"))
    produced = sorted([*Path("models").rglob("*.ckpt"), *Path("metrics/train").rglob("*.json")])  # relative to workdir, the cwd
    identical = [p for p in produced if p.read_bytes() == (REPO / p).read_bytes()]
    print(json.dumps({"fold": args.fold, "processes": 6 if args.separate else 1, "seconds": round(wall, 1), "six_stage_processes_seconds": round(separate, 1),
                      "files": len(produced), "byte_identical": len(identical),
                      "differing": [str(p) for p in produced if p not in identical]}))  # fmt: skip


if __name__ == "__main__":
    main()
