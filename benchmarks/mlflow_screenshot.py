"""Remake docs/figures/mlflow/compare_eth_ucy.png: MLflow's compare view of the ETH/UCY ablations.

A temporary database is filled from the committed metrics (potential_field.evaluation.dashboard), so the
picture does not depend on the local mlflow.db; an ``mlflow ui`` on 127.0.0.1 (a free port) serves it,
headless Chromium (Debian's ``chromium``) takes the screenshot, and the server is stopped.

    .venv/bin/python benchmarks/mlflow_screenshot.py [--fold zara1] [--out docs/figures/mlflow/compare_eth_ucy.png]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path
from urllib.parse import quote

REPO = Path(__file__).resolve().parents[1]
ABLATIONS = ["pf", "pf_stagewise", "pf_no_social", "pf_inertial", "cvm"]  # the rows docs/mlflow.md selects
CHROMIUM_FLAGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
    "--disable-component-update", "--disable-sync", "--hide-scrollbars",
]  # fmt: skip


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def wait_until_up(url: str, server: subprocess.Popen, seconds: float = 120) -> None:
    """Poll the server's health endpoint until it answers (or the server exits)."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if server.poll() is not None:
            sys.exit(f"error: mlflow ui exited with code {server.returncode} before answering")
        try:
            with urllib.request.urlopen(f"{url}/health", timeout=2) as response:
                if response.status == 200:
                    return
        except OSError:
            time.sleep(0.5)
    sys.exit(f"error: mlflow ui did not answer on {url} within {seconds:.0f} s")


def compare_runs(fold: str) -> tuple[list[str], str]:
    """The run ids of the fold's ablation rows (in ``ABLATIONS`` order) and their experiment id."""
    import mlflow

    from potential_field.tracking import EVALUATE_EXPERIMENT

    experiment = mlflow.get_experiment_by_name(EVALUATE_EXPERIMENT)
    runs = mlflow.search_runs([experiment.experiment_id], filter_string=f"tags.fold = '{fold}'", output_format="list")
    by_method = {run.data.tags["method"]: run.info.run_id for run in runs}
    return [by_method[m] for m in ABLATIONS], experiment.experiment_id


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fold", default="zara1", help="the ETH/UCY fold whose ablations are compared")
    parser.add_argument("--out", type=Path, default=REPO / "docs/figures/mlflow/compare_eth_ucy.png")
    parser.add_argument("--size", default="2000,1800", help="the browser window, width,height in pixels")
    parser.add_argument("--wait-ms", type=int, default=20000, help="Chromium's virtual time budget for the page to render")
    args = parser.parse_args()
    chromium = shutil.which("chromium") or sys.exit("error: chromium: not found (apt-get install -y chromium)")
    with tempfile.TemporaryDirectory(prefix="mlflow_screenshot_") as tmp:
        uri = f"sqlite:///{Path(tmp) / 'mlflow.db'}"
        os.environ["MLFLOW_TRACKING_URI"] = uri
        from potential_field.config import load_params
        from potential_field.evaluation.dashboard import log_committed_metrics

        log_committed_metrics(REPO, load_params(REPO / "params.yaml"))
        run_ids, experiment_id = compare_runs(args.fold)
        port = free_port()
        url = f"http://127.0.0.1:{port}"
        server = subprocess.Popen(
            [sys.executable, "-m", "mlflow", "ui", "--backend-store-uri", uri, "--default-artifact-root", str(Path(tmp) / "artifacts"),
             "--host", "127.0.0.1", "--port", str(port), "--workers", "1"],
            cwd=tmp, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
        )  # fmt: skip
        try:
            wait_until_up(url, server)
            page = (f"{url}/#/compare-runs?runs={quote(json.dumps(run_ids))}&experiments={quote(json.dumps([experiment_id]))}"
                    "&workflowType=machine_learning")  # the sidebar's "Model training" side, as docs/mlflow.md's links open it
            args.out.parent.mkdir(parents=True, exist_ok=True)
            shot = Path(tmp) / "shot.png"
            subprocess.run(
                [chromium, *CHROMIUM_FLAGS, f"--user-data-dir={Path(tmp) / 'chromium'}", f"--window-size={args.size}",
                 f"--screenshot={shot}", f"--virtual-time-budget={args.wait_ms}", page],
                check=True, timeout=300, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            )  # fmt: skip
            shutil.copyfile(shot, args.out)
        finally:
            os.killpg(server.pid, signal.SIGTERM)  # the server's own process group (uvicorn and its workers)
            server.wait(timeout=30)
    print(f"wrote {args.out}: the compare view of {args.fold}'s {', '.join(ABLATIONS)}")


if __name__ == "__main__":
    main()
