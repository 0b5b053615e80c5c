"""Errors raised for bad input from outside (files, arguments, models).

Every user mistake becomes a :class:`SurgpathInputError`, which the CLI prints as one line
and turns into exit code 2.
"""

from __future__ import annotations

from os import PathLike


class SurgpathInputError(ValueError):
    """Bad input from outside the program (a file, an argument, a model folder).

    Parameters
    ----------
    message : str
        What is wrong, in words a user understands.
    path : str or PathLike, optional
        The file or folder at fault.
    line : int, optional
        1-based line number inside ``path``.
    """

    def __init__(
        self, message: str, path: str | PathLike[str] | None = None, line: int | None = None
    ) -> None:
        self.message = message
        self.path = None if path is None else str(path)
        self.line = line
        super().__init__(self.__str__())

    def __str__(self) -> str:
        where = ""
        if self.path is not None:
            where = self.path if self.line is None else f"{self.path}, line {self.line}"
            where += ": "
        return f"{where}{self.message}"
