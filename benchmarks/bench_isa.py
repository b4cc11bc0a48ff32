"""Cost of the instruction-set pin (potential_field.isa): one command timed with and without it, in turns.

"with": the variables of ``PINS`` set to their pinned values, as a stage sets them (a command that does
not import the pin, such as benchmarks/bench_models.py, then runs pinned too). "without": each variable set to its
library's own choice for the CPU (numpy: nothing disabled, MKL_CBWR=AUTO, oneDNN: ALL, numba: host,
torch: the best it supports), so the libraries dispatch as if there were no pin. One untimed warm-up
run each (numba compiles its kernels for a new CPU target once), then ``--repeats`` timed runs of each,
alternating; prints every wall time and the medians.

    .venv/bin/python benchmarks/bench_isa.py [--repeats 3] -- python -m pipeline.label --dataset eth_ucy
    .venv/bin/python benchmarks/bench_isa.py -- python benchmarks/bench_models.py --threads 2
"""

import argparse
import os
import statistics
import subprocess
import sys
import time

from potential_field.isa import PINS

UNPINNED = {  # every variable the pin sets (PINS and OpenCV's), to its no-pin value
    "NPY_DISABLE_CPU_FEATURES": "",
    "OPENBLAS_CORETYPE": "",  # empty: OpenBLAS detects the CPU
    "MKL_CBWR": "AUTO",
    "ATEN_CPU_CAPABILITY": "",  # empty: torch picks the best the CPU supports
    "ONEDNN_MAX_CPU_ISA": "ALL",
    "NUMBA_CPU_NAME": "host",
    "OPENCV_CPU_DISABLE": "",
}


def timed(command: list[str], env: dict[str, str]) -> float:
    """Wall seconds of one successful run of ``command``."""
    start = time.perf_counter()
    subprocess.run(command, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("command", nargs=argparse.REMAINDER, help="the command, after --")
    args = parser.parse_args()
    command = [sys.executable if word == "python" else word for word in args.command if word != "--"]
    assert set(PINS) < set(UNPINNED)
    clean = {k: v for k, v in os.environ.items() if k not in UNPINNED}
    envs = {"with pin": clean | PINS, "without pin": clean | UNPINNED}
    for env in envs.values():
        timed(command, env)
    seconds: dict[str, list[float]] = {name: [] for name in envs}
    for _ in range(args.repeats):
        for name, env in envs.items():
            seconds[name].append(timed(command, env))
    for name, runs in seconds.items():
        print(f"{name}: median {statistics.median(runs):.2f} s ({', '.join(f'{s:.2f}' for s in runs)})")


if __name__ == "__main__":
    main()
