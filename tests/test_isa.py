"""The instruction-set pin (potential_field.isa): set before numpy loads in every stage and in the
``potential-field`` command, overridable by the user, and the data stages' bytes do not depend on it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import REPO
from test_pipeline_e2e import dvc
from test_reproduce import project_copy
from tiny_dvc import lock_outs
from potential_field.data.checks import apply_homography
from potential_field.isa import PINS, cpu_flags, opencv_disabled

PINNED = (*PINS, "OPENCV_CPU_DISABLE")

# Below the pin: no AVX2/FMA in the pinned libraries (numpy's x86-64-v2 baseline, OpenBLAS's Nehalem
# kernels, torch's and oneDNN's SSE paths, OpenCV without AVX). A data stage must write the same bytes
# under it. glibc's libm keeps its FMA variants (outside the pin: RELIABILITY.md, "Determinism across CPUs").
FORCED_LOWER = {
    "NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4 AVX512_ICL AVX512_SPR",
    "OPENBLAS_CORETYPE": "Nehalem",
    "MKL_CBWR": "COMPATIBLE",
    "ATEN_CPU_CAPABILITY": "default",
    "ONEDNN_MAX_CPU_ISA": "SSE41",
    "NUMBA_CPU_NAME": "generic",
    "OPENCV_CPU_DISABLE": "AVX2,FP16,AVX",
}

# What a stage process reports about its libraries' dispatch, printed as JSON.
REPORT = """
import json, os, sys
import {entry}
import numba, numpy, torch
from numpy._core._multiarray_umath import __cpu_features__
print(json.dumps({{
    "env": {{name: os.environ.get(name) for name in {pinned!r}}},
    "numpy_x86_v3": __cpu_features__["X86_V3"], "numpy_x86_v4": __cpu_features__["X86_V4"],
    "torch": torch.backends.cpu.get_cpu_capability(), "numba": numba.config.CPU_NAME,
}}))
"""


def clean_env(**extra: str) -> dict[str, str]:
    """This environment without any pinned variable, plus ``extra``: a process as a user starts it."""
    return {**{k: v for k, v in os.environ.items() if k not in PINNED}, **extra}


def python(*args: str, env: dict[str, str], cwd: Path = REPO) -> subprocess.CompletedProcess:
    done = subprocess.run([sys.executable, *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    return done


def imported_before_numpy(args: list[str]) -> list[str]:
    """First-party modules whose import finished before numpy's started (``-X importtime`` order)."""
    lines = python("-X", "importtime", *args, env=clean_env()).stderr.splitlines()
    names = [line.rsplit("|", 1)[1].strip() for line in lines if line.startswith("import time:") and "|" in line]
    return names[: names.index("numpy")]


@pytest.mark.parametrize("args", [["-m", "pipeline.label", "--help"], ["-c", "import potential_field.cli"]])
def test_pin_imported_before_numpy(args: list[str]) -> None:
    assert "potential_field.isa" in imported_before_numpy(args)


def dispatch_report(entry: str, env: dict[str, str]) -> dict:
    return json.loads(python("-c", REPORT.format(entry=entry, pinned=PINNED), env=env).stdout)


def test_stage_process_is_pinned_at_avx2() -> None:
    report = dispatch_report("pipeline", clean_env())
    assert {name: report["env"][name] for name in PINS} == PINS
    assert not report["numpy_x86_v4"] and report["numba"] == "generic"
    assert report["torch"] in {"AVX2", "DEFAULT"}  # never AVX512: this machine has AVX2 (README)


def test_user_setting_overrides_the_pin() -> None:
    report = dispatch_report("pipeline", clean_env(NPY_DISABLE_CPU_FEATURES="X86_V3 X86_V4", ATEN_CPU_CAPABILITY="default"))
    assert report["env"]["NPY_DISABLE_CPU_FEATURES"] == "X86_V3 X86_V4" and report["env"]["OPENBLAS_CORETYPE"] == "Haswell"
    assert not report["numpy_x86_v3"] and report["torch"] == "DEFAULT"


def test_opencv_disables_only_the_features_the_cpu_has(tmp_path: Path) -> None:
    zen3 = {"sse4_2", "avx", "avx2", "fma", "f16c"}
    zen4 = zen3 | {"avx512f", "avx512cd", "avx512bw", "avx512dq", "avx512vl", "avx512_vnni"}
    assert opencv_disabled(zen3) == ""
    assert opencv_disabled(zen4) == "AVX512-SKX,AVX512-CLX"
    assert opencv_disabled(zen4 | {"avx_vnni"}) == "AVX_VNNI,AVX512-SKX,AVX512-CLX"
    assert opencv_disabled(zen3 | {"avx512f"}) == ""  # AVX512-SKX needs all five
    cpuinfo = tmp_path / "cpuinfo"
    cpuinfo.write_text("processor\t: 0\nflags\t\t: fpu sse2 avx2\nbugs\t\t: none\n")
    assert cpu_flags(cpuinfo) == {"fpu", "sse2", "avx2"}
    assert cpu_flags(tmp_path / "missing") == set()


def test_homography_divides_by_w() -> None:
    matrix = np.array([[2.0, 0, 1], [0, 3, 0], [0, 0, 2]])
    np.testing.assert_array_equal(apply_homography(matrix, np.array([[1.0, 1], [3, -2]])), [[1.5, 1.5], [3.5, -3]])


def test_homography_fuses_the_multiply_add_on_any_cpu() -> None:
    # u = fma(x, m0, y * m1) + m2 with x = m0 = 1 + 2^-30, y * m1 = -(1 + 2^-29): the exact product
    # 1 + 2^-29 + 2^-60 less 1 + 2^-29 is 2^-60; a separate multiply rounds the product and gives 0.
    x = 1 + 2.0**-30
    matrix = np.array([[x, -(1 + 2.0**-29), 0], [0, 1, 0], [0, 0, 1]])
    assert apply_homography(matrix, np.array([[x, 1.0]])).tolist() == [[2.0**-60, 1.0]]


def test_homography_maps_w_near_zero_or_nan_to_origin_as_opencv() -> None:
    matrix = np.array([[1.0, 0, 0], [0, 1, 0], [1, 0, 0]])  # w = x
    points = np.array([[0.0, 5], [1e-17, 3], [np.nan, 1], [-2, 1]])
    np.testing.assert_array_equal(apply_homography(matrix, points), [[0, 0], [0, 0], [0, 0], [1, -0.5]])


# The data stages of eth_ucy, the dataset whose pixel columns come through homographies.
DATA_STAGES = [f"{stage}@eth_ucy" for stage in ("ingest", "windows", "label", "neighbours", "patches")]


@pytest.mark.slow
def test_data_stages_identical_below_the_pin(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The bundled data's eth_ucy stages, every library forced below the pin, give dvc.lock's committed
    hashes (which tests/test_reproduce.py checks the pinned run gives)."""
    for name, value in FORCED_LOWER.items():
        monkeypatch.setenv(name, value)
    monkeypatch.setenv("MLFLOW_TRACKING_URI", f"sqlite:///{tmp_path / 'mlflow.db'}")
    project = project_copy(tmp_path)
    dvc(project, "repro", "neighbours@eth_ucy", "patches@eth_ucy")
    ours, committed = (lock_outs(root) for root in (project, REPO))
    assert {stage: ours[stage] for stage in DATA_STAGES} == {stage: committed[stage] for stage in DATA_STAGES}
