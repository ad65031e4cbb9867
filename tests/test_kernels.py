"""Portable kernels (benchmark/kernels.py): the same floats whichever kernels this CPU would
otherwise pick (other CPUs emulated by the variables that cap ATen's, oneDNN's, MKL's and NumPy's
instruction sets), a clear error when they are chosen after torch has computed, and the CPU as a
record names it."""

from __future__ import annotations

import os
import subprocess
import sys

from benchmark import kernels

# A few training steps of a small conv net: convolutions, a norm, a linear layer, fused AdamW.
TRAIN = """
import hashlib, sys
from benchmark import kernels
kernels.use(sys.argv[1])
import torch
torch.manual_seed(0)
net = torch.nn.Sequential(torch.nn.Conv2d(3, 16, 3, padding=1), torch.nn.GroupNorm(4, 16), torch.nn.SiLU(),
                          torch.nn.Conv2d(16, 8, 3, stride=2), torch.nn.Flatten(), torch.nn.Linear(8 * 11 * 15, 4))
x = torch.randn(16, 3, 24, 32)
opt = torch.optim.AdamW(net.parameters(), lr=1e-2, fused=True)
for _ in range(5):
    loss = net(x).square().mean()
    opt.zero_grad()
    loss.backward()
    opt.step()
print(hashlib.sha256(b"".join(p.detach().numpy().tobytes() for p in net.parameters())).hexdigest())
"""

# What another x86-64 CPU would make each library pick: AVX2-only (most AMD and older Intel), and
# the plain x86-64 baseline; the CPU's own choice is the first.
CPUS = {
    "this CPU": {},
    "AVX2 CPU": {"ATEN_CPU_CAPABILITY": "avx2", "DNNL_MAX_CPU_ISA": "AVX2", "MKL_ENABLE_INSTRUCTIONS": "AVX2",
                 "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR"},
    "x86-64 baseline": {"ATEN_CPU_CAPABILITY": "default", "DNNL_MAX_CPU_ISA": "SSE41",
                        "MKL_ENABLE_INSTRUCTIONS": "SSE4_2", "NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4 AVX512_ICL AVX512_SPR"},
}


def weights(kernels: str, env: dict[str, str], cores: str | None = None) -> str:
    clean = {k: v for k, v in os.environ.items() if k not in {"ATEN_CPU_CAPABILITY", "MKL_CBWR"}}
    command = [sys.executable, "-c", TRAIN, kernels]
    if cores is not None:
        command = ["taskset", "-c", cores, *command]
    return subprocess.run(command, env={**clean, **env}, capture_output=True, text=True, check=True).stdout.strip()


def test_portable_kernels_give_the_same_weights_on_every_emulated_cpu():
    digests = {name: weights("portable", env) for name, env in CPUS.items()}
    assert len(set(digests.values())) == 1, digests
    if hasattr(os, "sched_getaffinity") and len(os.sched_getaffinity(0)) > 1:
        assert weights("portable", {}, cores="0") == digests["this CPU"]  # one core instead of several


def test_native_kernels_differ_between_those_cpus():
    """The check above could fail: without the pins, the same steps give other floats."""
    native = {name: weights("native", env) for name, env in CPUS.items()}
    assert native["x86-64 baseline"] != native["this CPU"]


def test_portable_kernels_after_the_first_tensor_operation_is_an_error():
    late = "import torch; torch.ones(4).sum()\nfrom benchmark import kernels\nkernels.use('portable')"
    env = {k: v for k, v in os.environ.items() if k not in {"ATEN_CPU_CAPABILITY", "MKL_CBWR"}}
    out = subprocess.run([sys.executable, "-c", late], env=env, capture_output=True, text=True)
    assert out.returncode == 1 and "KernelError: portable kernels: torch already dispatches to" in out.stderr


def test_a_bare_vm_cpu_name_gets_its_family_and_model(tmp_path):
    """Two generations of VM that both call themselves "AMD EPYC" are told apart in a record."""
    info = tmp_path / "cpuinfo"
    cpu = "processor\t: {n}\nvendor_id\t: AuthenticAMD\ncpu family\t: 26\nmodel\t\t: 2\nmodel name\t: AMD EPYC\n"
    info.write_text(cpu.format(n=0) + "\n" + cpu.format(n=1).replace("26", "25"))
    assert kernels.cpu_name(info) == "AMD EPYC (family 26, model 2)"
    info.write_text("processor\t: 0\nBogoMIPS\t: 50.00\n")  # no model name (an ARM board): the platform's
    assert kernels.cpu_name(info) and "family" not in kernels.cpu_name(info)
