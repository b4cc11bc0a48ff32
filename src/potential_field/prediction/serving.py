"""A registered fold served over HTTP by MLflow's own model server, and a client for it.

The server is MLflow's (``mlflow models serve -m models:/potential-field-<fold>/latest --env-manager local``,
docs/mlflow.md); this module only starts it, speaks its JSON protocol (the tracks as ``dataframe_split``,
K and the seed as ``params``; the answer's ``predictions`` records are the table ``potential-field predict``
writes) and sends it a bounded load. The standard library's HTTP client is enough for that, so no client
package is added. Bad input comes back as a 400 whose ``message`` ends with the command's ``error:`` line
(``FoldModel.predict`` raises MLflow's INVALID_PARAMETER_VALUE).
"""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from collections.abc import Mapping
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

JSON = {"Content-Type": "application/json"}


@dataclass(frozen=True)
class Answer:
    """One request's HTTP status, its decoded JSON body (None if it was not JSON) and its latency."""

    status: int
    body: Any
    seconds: float


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on now."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def serve_command(model_uri: str, port: int, workers: int = 1) -> list[str]:
    """MLflow's server for ``model_uri`` on 127.0.0.1:``port``, in this Python environment, with ``workers`` uvicorn workers."""
    mlflow = [sys.executable, "-m", "mlflow"]
    return [*mlflow, "models", "serve", "-m", model_uri, "-h", "127.0.0.1", "-p", str(port), "--env-manager", "local", "-w", str(workers)]


def start_server(
    model_uri: str, port: int, log: Path, env: Mapping[str, str] | None = None, timeout_s: float = 300.0, workers: int = 1
) -> subprocess.Popen:  # fmt: skip
    """Start ``serve_command`` in its own process group (its output to ``log``) and return it once
    ``/ping`` answers 200; a server that exits or stays silent for ``timeout_s`` is stopped, and the
    error names its log."""
    environment = {**os.environ, **(env or {})}
    # MLflow execs `uvicorn` by name: this environment's bin/ first, as the venv's activation would put it
    environment["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), environment.get("PATH", "")])
    with log.open("wb") as out:
        server = subprocess.Popen(serve_command(model_uri, port, workers), stdout=out, stderr=subprocess.STDOUT, env=environment, start_new_session=True)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if server.poll() is not None:
            raise RuntimeError(f"mlflow models serve exited with {server.returncode}; its output: {log}")
        try:
            if request(f"http://127.0.0.1:{port}/ping", None, timeout_s=5).status == 200:
                return server
        except OSError:
            pass  # not listening yet
        time.sleep(0.5)
    stop_server(server)
    raise RuntimeError(f"mlflow models serve did not answer /ping within {timeout_s:.0f} s; its output: {log}")


def stop_server(server: subprocess.Popen) -> None:
    """Stop the server and its workers (the whole process group)."""
    if server.poll() is None:
        os.killpg(server.pid, signal.SIGTERM)
        try:
            server.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(server.pid, signal.SIGKILL)
            server.wait()


def request_body(tracks: pd.DataFrame, params: Mapping[str, Any] | None = None) -> bytes:
    """The JSON of an /invocations request: ``tracks`` (frame, agent_id, x, y) as ``dataframe_split`` and
    ``params`` (k, seed, image, homography). A NaN is written as JSON's ``NaN``, which the server reads."""
    split = {"columns": list(tracks.columns), "data": tracks.to_numpy(dtype=object).tolist()}
    return json.dumps({"dataframe_split": split, "params": dict(params or {})}).encode()


def request(url: str, body: bytes | None, timeout_s: float = 60.0) -> Answer:
    """POST ``body`` (GET where None) to ``url``: the status, the JSON answer and the seconds it took; an
    HTTP error status is an answer too, not an exception."""
    started = time.perf_counter()
    call = urllib.request.Request(url, data=body, headers=JSON if body is not None else {}, method="POST" if body is not None else "GET")
    try:
        with urllib.request.urlopen(call, timeout=timeout_s) as response:
            status, raw = response.status, response.read()
    except urllib.error.HTTPError as exc:
        status, raw = exc.code, exc.read()
    seconds = time.perf_counter() - started
    try:
        decoded = json.loads(raw) if raw.strip() else None
    except ValueError:
        decoded = None
    return Answer(status, decoded, seconds)


def predictions(answer: Answer) -> pd.DataFrame:
    """A 200 answer's ``predictions`` as the table ``potential-field predict`` writes (its column order)."""
    if answer.status != 200:
        raise RuntimeError(f"the server answered {answer.status}: {answer.body}")
    return pd.DataFrame.from_records(answer.body["predictions"], columns=["agent_id", "sample", "step", "frame", "x", "y"])


def error_line(answer: Answer) -> str:
    """The ``error:`` line of a 4xx answer's message (MLflow puts the request's data before it)."""
    message = (answer.body or {}).get("message", "") if isinstance(answer.body, dict) else ""
    lines = [line for line in message.splitlines() if "error: " in line]
    return lines[-1][lines[-1].index("error: "):] if lines else message


def bounded_load(url: str, body: bytes, requests: int, concurrency: int) -> dict[str, float | int]:
    """Send ``body`` ``requests`` times, ``concurrency`` at a time, and stop: the latency's median and
    99th percentile in milliseconds, the requests per second, and how many did not answer 200."""
    started = time.perf_counter()
    with ThreadPoolExecutor(concurrency) as pool:
        answers = list(pool.map(lambda _: request(url, body), range(requests)))
    wall = time.perf_counter() - started
    latencies = np.array([answer.seconds for answer in answers]) * 1e3
    return {
        "requests": requests, "concurrency": concurrency, "errors": sum(answer.status != 200 for answer in answers),
        "p50_ms": round(float(np.percentile(latencies, 50)), 2), "p99_ms": round(float(np.percentile(latencies, 99)), 2),
        "requests_per_s": round(requests / wall, 1) if wall > 0 else math.inf,
    }  # fmt: skip
