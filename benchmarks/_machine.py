"""What machine a benchmark ran on (shared by the benchmark scripts)."""

from __future__ import annotations

import platform
import subprocess


def cpu_model() -> str:
    """The CPU model name from ``lscpu`` (or the platform string where lscpu is missing)."""
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        for line in out.splitlines():
            if line.startswith("Model name"):
                return line.split(":", 1)[1].strip()
    except (OSError, subprocess.CalledProcessError):
        pass
    return platform.processor() or platform.machine() or "unknown"
