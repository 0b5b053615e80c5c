"""surgpath: AI-based surgical skill transfer.

Instrument motion in, a suggested expert-like path out. Every stage speaks
:class:`surgpath.trajectory.Trajectory`.
"""

from surgpath.errors import SurgpathInputError
from surgpath.trajectory import (
    Trajectory,
    read_dataset,
    read_trajectory,
    write_dataset,
    write_trajectory,
)

__version__ = "0.1.0"

__all__ = [
    "SurgpathInputError",
    "Trajectory",
    "__version__",
    "read_dataset",
    "read_trajectory",
    "write_dataset",
    "write_trajectory",
]
