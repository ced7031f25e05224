"""What a benchmark ran on: CPU, threads, library versions, device, and how loaded the machine was."""
from __future__ import annotations

import os
import platform
from pathlib import Path

import numpy as np
import torch

THREAD_ENV = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "LD_PRELOAD")  # recorded when set, with MALLOC_*


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo`` on Linux, else what ``platform`` says)."""
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.exists():
        for line in cpuinfo.read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor() or platform.machine()


def load_average() -> list[float] | None:
    """1, 5 and 15-minute load averages (runnable processes), where the OS reports them."""
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except (AttributeError, OSError):
        return None


def machine_info(device: torch.device) -> dict:
    """The machine, the threads torch uses and the device the benchmarks ran on."""
    info = {
        "cpu": cpu_model(),
        "cpu_count": os.cpu_count(),
        "torch": torch.__version__,
        "torch_threads": torch.get_num_threads(),
        "torch_interop_threads": torch.get_num_interop_threads(),
        "numpy": np.__version__,
        "python": platform.python_version(),
        "platform": platform.platform(),
        "device": str(device),
        "env": {k: v for k, v in os.environ.items() if k in THREAD_ENV or k.startswith("MALLOC_")},
        "load_average_start": load_average(),
    }
    if device.type == "cuda":
        info["gpu"] = torch.cuda.get_device_name(device)
    return info
