"""Peak memory and duration of every pipeline stage process while a command runs (Linux /proc).

Runs the command (e.g. a forced full ``dvc repro``), polls every process it starts whose command line is a
stage script (``python -m pipeline.<stage> ...``) and records its peak resident set (``VmHWM``, the
kernel's high-water mark, so short peaks between polls are not missed) and how long it was seen.
Writes a JSON record and prints a Markdown table; the command's exit status is returned.

    PATH=.venv/bin:$PATH .venv/bin/python benchmarks/stage_memory.py --out benchmarks/results/repro_memory.json -- dvc repro -f
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path


def parent_of(pid: int) -> int:
    """The parent pid (0 once the process has gone)."""
    try:
        return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])
    except (OSError, IndexError, ValueError):
        return 0


def descends_from(pid: int, ancestor: int) -> bool:
    while pid > 1:
        if pid == ancestor:
            return True
        pid = parent_of(pid)
    return False


def stage_processes(ancestor: int) -> dict[int, str]:
    """pid -> ``pipeline.<stage> <args>`` of the running stage processes started by ``ancestor``."""
    found = {}
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            argv = (proc / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        args = [a.decode(errors="replace") for a in argv if a]
        if "-m" in args and args.index("-m") + 1 < len(args) and args[args.index("-m") + 1].startswith("pipeline."):
            if descends_from(int(proc.name), ancestor):
                found[int(proc.name)] = " ".join(args[args.index("-m") + 1 :])
    return found


def peak_rss_mb(pid: int) -> float | None:
    """The process's peak resident set so far, in MB (None once it has gone)."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    except OSError:
        return None
    return None


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--interval", type=float, default=0.2)
    parser.add_argument("command", nargs=argparse.REMAINDER)
    args = parser.parse_args()
    command = args.command[1:] if args.command[:1] == ["--"] else args.command
    started = time.monotonic()
    child = subprocess.Popen(command)
    stages: dict[str, dict[str, float]] = {}
    while child.poll() is None:
        now = time.monotonic() - started
        for pid, name in stage_processes(child.pid).items():
            rss = peak_rss_mb(pid)
            if rss is None:
                continue
            entry = stages.setdefault(name, {"peak_rss_mb": 0.0, "first_seen_s": now, "last_seen_s": now})
            entry["peak_rss_mb"] = max(entry["peak_rss_mb"], rss)
            entry["last_seen_s"] = now
        time.sleep(args.interval)
    wall = time.monotonic() - started
    record = {
        "command": " ".join(command),
        "exit_status": child.returncode,
        "wall_seconds": round(wall, 1),
        "stages": {
            name: {"peak_rss_mb": round(e["peak_rss_mb"], 1), "seconds": round(e["last_seen_s"] - e["first_seen_s"], 1)}
            for name, e in sorted(stages.items())
        },
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(record, indent=2) + "\n")
    print(f"\n{record['command']}: exit {child.returncode}, {wall / 60:.1f} min wall")
    print("| stage process | peak RSS (MB) | seconds |\n|---|---|---|")
    for name, entry in record["stages"].items():
        print(f"| `{name}` | {entry['peak_rss_mb']:,.0f} | {entry['seconds']:,.0f} |")
    return child.returncode


if __name__ == "__main__":
    sys.exit(main())
