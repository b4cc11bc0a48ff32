"""Pin the instruction set the numerical libraries dispatch to: AVX2 + FMA (x86-64-v3, Haswell level).

numpy, OpenBLAS, MKL, PyTorch, oneDNN, numba and OpenCV each pick kernels for the CPU they run on at
run time, and an AVX-512 kernel may round its last bits differently from the AVX2 one. Pinned to the
AVX2 level, which every x86-64 CPU of the last decade has and which the committed ``dvc.lock`` was
written on, a stage computes the same bits on any such CPU (RELIABILITY.md, "Determinism across CPUs").

Importing this module sets environment variables, so it must run before numpy, torch, numba or cv2
are imported: ``pipeline/__init__.py`` (every stage) and the ``potential-field`` command import it first.
Worker processes inherit the variables. Each is set with ``os.environ.setdefault``: a variable you set
yourself wins (e.g. ``ATEN_CPU_CAPABILITY=avx512`` for speed, giving up byte-identity).
"""

import os
from pathlib import Path

# Variable -> the value that caps its library at AVX2 + FMA.
PINS = {
    "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR",  # numpy's dispatch targets above x86-64-v3
    "OPENBLAS_CORETYPE": "Haswell",  # numpy's and scipy's OpenBLAS
    "MKL_CBWR": "AVX2",  # torch's MKL (BLAS)
    "ATEN_CPU_CAPABILITY": "avx2",  # torch's own CPU kernels
    "ONEDNN_MAX_CPU_ISA": "AVX2",  # torch's oneDNN (convolutions)
    "NUMBA_CPU_NAME": "generic",  # the raster kernel, compiled for plain x86-64 (fields/raster.py)
}

# OpenCV's dispatch targets above AVX2 and the /proc/cpuinfo flags each needs: OpenCV warns about
# disabling a feature the CPU lacks, so only those present are listed.
OPENCV_ABOVE_AVX2 = {
    "AVX_VNNI": {"avx_vnni"},
    "AVX512-SKX": {"avx512f", "avx512cd", "avx512bw", "avx512dq", "avx512vl"},
    "AVX512-CLX": {"avx512f", "avx512cd", "avx512bw", "avx512dq", "avx512vl", "avx512_vnni"},
}


def cpu_flags(cpuinfo: Path = Path("/proc/cpuinfo")) -> set[str]:
    """The CPU's feature flags as Linux lists them (empty where there is no /proc/cpuinfo)."""
    try:
        text = cpuinfo.read_text()
    except OSError:
        return set()
    return next((set(line.split(":", 1)[1].split()) for line in text.splitlines() if line.startswith("flags")), set())


def opencv_disabled(flags: set[str]) -> str:
    """OPENCV_CPU_DISABLE's value: the dispatch targets above AVX2 that this CPU has."""
    return ",".join(name for name, needs in OPENCV_ABOVE_AVX2.items() if needs <= flags)


for variable, value in PINS.items():
    os.environ.setdefault(variable, value)
if "OPENCV_CPU_DISABLE" not in os.environ and (above := opencv_disabled(cpu_flags())):
    os.environ["OPENCV_CPU_DISABLE"] = above
