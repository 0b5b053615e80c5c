"""What machine a benchmark ran on (shared by the benchmark scripts)."""

from __future__ import annotations

from surgpath.io_utils import cpu_model

__all__ = ["cpu_model"]
