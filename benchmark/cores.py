"""How many cores this process may use: a SLURM job's allocation, else the CPU affinity mask.

`os.cpu_count()` counts the machine's cores, not the process's: inside a one-CPU SLURM job on a
big node it would start dozens of collection workers on one core.
"""

from __future__ import annotations

import os


def usable_cores() -> int:
    slurm = os.environ.get("SLURM_CPUS_PER_TASK", "")
    if slurm.isdigit() and int(slurm) > 0:
        return int(slurm)
    try:
        return len(os.sched_getaffinity(0)) or 1
    except AttributeError:  # no affinity masks on this platform (macOS)
        return os.cpu_count() or 1
