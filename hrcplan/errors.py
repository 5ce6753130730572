"""The one error type for a user's mistake: the CLI prints it as one line and exits 2.

A plain exception: the library raises it without importing the command line (``import
hrcplan.workspace`` pulls in no typer); :func:`hrcplan.cli.main` turns it into the line
``hrcplan: error: FILE: KEY (line N): PROBLEM`` and exit code 2.
"""

from __future__ import annotations

from pathlib import Path

MAX_PART_CHARS = 300  # a file name, key or problem longer than this is cut in the message


def printable(text: object, limit: int = MAX_PART_CHARS) -> str:
    """``text`` safe for one terminal line: control characters (newlines, escapes) shown as escapes,
    cut to ``limit`` characters."""
    s = str(text)
    if not s.isprintable():
        s = "".join(c if c.isprintable() else repr(c)[1:-1] for c in s)
    return s if len(s) <= limit else s[: limit - 3] + "..."


class InputError(Exception):
    """Bad input from the user: a file, the key in it (and its line when known) and the problem.

    Parameters
    ----------
    problem : what is wrong, in a few words
    file : the file it is in (a workspace, a motion or model file), if any
    key : the dotted key in the file, or the command-line option (``--q``)
    line : 1-based line of the key in the file, when known
    """

    exit_code = 2

    def __init__(self, problem: str, file: str | Path | None = None, key: str | None = None,
                 line: int | None = None):
        self.problem = problem
        self.file = str(file) if file is not None else None
        self.key = key
        self.line = line
        super().__init__(self.one_line())

    def one_line(self) -> str:
        """``FILE: KEY (line N): PROBLEM``, the parts that are known, on one line whatever they contain."""
        where = []
        if self.file:
            where.append(printable(self.file))
        if self.key:
            where.append(printable(self.key) + (f" (line {self.line})" if self.line else ""))
        elif self.line:
            where.append(f"line {self.line}")
        return ": ".join(where + [printable(self.problem, 2 * MAX_PART_CHARS)])

    def within(self, file: str | Path, key: str, line: int | None = None) -> "InputError":
        """This error as found through ``file``'s ``key`` (e.g. a motion file a workspace names): the
        auxiliary file goes into the problem text, the referring file and key in front."""
        inner = f"{self.file}: " if self.file else ""
        inner += f"{self.key}: " if self.key and self.key != key else ""
        if self.line and not self.key:
            inner += f"line {self.line}: "
        return InputError(inner + self.problem, file, key, line)
