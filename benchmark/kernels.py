"""Which CPU kernels torch computes with: `native` (the fastest this CPU has) or `portable` (the
same floats on every x86-64 CPU), chosen by the profile's `kernels` key (`ci` is portable).

fp32 results depend on the kernels that compute them: ATen's vectorised loops are compiled once
per instruction set (default, AVX2, AVX-512) and picked at run time by the CPU; oneDNN picks its
convolutions by ISA (AVX2, AVX-512, AMX); MKL's GEMMs by CPU and vendor; and the reductions split
their work by thread count. Each sums in its own order, and 150 training steps of a tiny model
carry the last digits into other weights and other closed-loop rollouts. Portable mode pins all
of them: ATen's `default` loops (plain x86-64), oneDNN and NNPACK off (convolutions fall back to
ATen's im2col + GEMM), MKL's conditional numerical reproducibility (`MKL_CBWR=COMPATIBLE`, the
same code path on every Intel or compatible CPU), and one intra-op thread. NumPy, which the
simulator and sensors compute with, is capped at its AVX2 loops for every profile, when the package
is imported (benchmark/__init__.py): so the portable results hold on CPUs with AVX2, which every
CPU this project runs on has (NumPy's SSE-only loops render other images). It costs about 2x in
speed (docs/reliability.md). The ATen and MKL choices are made once per process, at the first
kernel torch dispatches, so `use("portable")` must come before any tensor operation.
"""

from __future__ import annotations

import ctypes
import os
from pathlib import Path

KERNELS = ("native", "portable")
NUMPY_CAPPED = ("X86_V4", "AVX512_ICL", "AVX512_SPR")  # NPY_DISABLE_CPU_FEATURES, set in benchmark/__init__.py
PORTABLE_ENV = {"ATEN_CPU_CAPABILITY": "default", "MKL_CBWR": "COMPATIBLE"}
_MKL_CBWR_BRANCH, _MKL_CBWR_AUTO = 1, 1  # mkl_service.h


def training_layout(kernels: str, model):
    """The model in the memory layout its training is fastest in: channels last under native
    kernels (oneDNN's convolutions; 7-16 % more iterations/s for MILE small, docs/speed.md), as
    built under portable ones (ATen's im2col convolutions, whose floats the ci records hold)."""
    import torch

    return model.to(memory_format=torch.channels_last) if kernels == "native" else model


class KernelError(RuntimeError):
    """Portable kernels asked for after torch had already picked native ones in this process."""


def use(kernels: str) -> None:
    """Make torch compute with `kernels` from now on in this process."""
    if kernels not in KERNELS:
        raise ValueError(f"kernels must be one of {', '.join(KERNELS)}, got {kernels!r}")
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")  # before torch starts its thread pool
    if kernels == "native":
        import torch

        torch.backends.mkldnn.enabled = True
        torch.backends.nnpack.set_flags(True)
        return
    os.environ.update(PORTABLE_ENV)
    import torch

    torch.backends.mkldnn.enabled = False
    torch.backends.nnpack.set_flags(False)
    torch.set_num_threads(1)
    capability = torch.backends.cpu.get_cpu_capability()
    if capability != "DEFAULT":
        raise KernelError(f"portable kernels: torch already dispatches to {capability} in this process "
                          "(choose the kernels before the first tensor operation)")
    branch = mkl_cbwr_branch()
    if branch == _MKL_CBWR_AUTO:
        raise KernelError("portable kernels: MKL had already chosen its code path in this process "
                          "(choose the kernels before the first tensor operation)")
    wide = numpy_avx512()
    if wide:
        raise KernelError(f"portable kernels: NumPy dispatches to {', '.join(wide)} in this process "
                          "(it was imported before benchmark, which caps it at AVX2)")


def numpy_avx512() -> list[str]:
    """NumPy's AVX-512 dispatch targets that are on in this process (none under benchmark's cap)."""
    from numpy._core._multiarray_umath import __cpu_features__

    return [name for name in NUMPY_CAPPED if __cpu_features__.get(name)]


def mkl_cbwr_branch() -> int | None:
    """MKL's numerical-reproducibility branch (1: auto, per CPU), read through the MKL that torch
    links; None where that library does not export it (a torch built without MKL, not Linux)."""
    import torch

    library = Path(torch.__file__).parent / "lib" / "libtorch_cpu.so"
    try:
        return int(ctypes.CDLL(str(library)).mkl_serv_cbwr_get(_MKL_CBWR_BRANCH))
    except (OSError, AttributeError):
        return None


def describe() -> dict:
    """What the floats of this process depend on, for a record: the CPU, ATen's kernel family,
    whether oneDNN is on, MKL's branch, the intra-op threads and NumPy's AVX-512 loops in use."""
    import torch

    return {"cpu": cpu_name(), "aten": torch.backends.cpu.get_cpu_capability().lower(),
            "onednn": torch.backends.mkldnn.enabled, "mkl_cbwr": mkl_cbwr_branch(), "threads": torch.get_num_threads(),
            "numpy_avx512": numpy_avx512()}


def cpu_name(cpuinfo: Path = Path("/proc/cpuinfo")) -> str:
    """The CPU's model name with its family and model numbers (/proc/cpuinfo: a VM's name can be
    as bare as "AMD EPYC", which spans generations), else the platform's processor string."""
    try:
        first = cpuinfo.read_text().split("\n\n")[0]  # the first processor's block
        fields = {k.strip(): v.strip() for k, v in (line.split(":", 1) for line in first.splitlines() if ":" in line)}
        if "model name" in fields:
            numbers = [f"{key.split()[-1]} {fields[key]}" for key in ("cpu family", "model") if key in fields]
            return fields["model name"] + (f" ({', '.join(numbers)})" if numbers else "")
    except OSError:
        pass
    import platform

    return platform.processor() or platform.machine()
