"""The one error type for a user's mistake: the CLI prints it as one line and exits 2.

It is a ClickException (typer vendors click), so typer shows it as that one line (no traceback) wherever it is raised.
"""

from __future__ import annotations

import sys
from pathlib import Path

from typer._click.exceptions import ClickException


class InputError(ClickException):
    """Bad input from the user: a file, the key in it (and its line when known) and the problem.

    The CLI turns it into a single line ``FILE: KEY (line N): PROBLEM`` on stderr and exit code 2.
    """

    def __init__(self, problem: str, file: str | Path | None = None, key: str | None = None,
                 line: int | None = None):
        self.problem = problem
        self.file = str(file) if file is not None else None
        self.key = key
        self.line = line
        super().__init__(self.one_line())

    exit_code = 2

    def show(self, file=None) -> None:
        print(f"hrcplan: error: {self.one_line()}", file=file or sys.stderr)

    def one_line(self) -> str:
        where = []
        if self.file:
            where.append(self.file)
        if self.key:
            where.append(self.key + (f" (line {self.line})" if self.line else ""))
        elif self.line:
            where.append(f"line {self.line}")
        return ": ".join(where + [self.problem])
