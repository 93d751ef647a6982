"""One error type for bad input, so the command line can print it as one line and exit 2.

The one error format (README, "Bad input never produces a traceback"): ``str(err)`` is

- ``<file>:<line>: <expected>, <found>`` where the problem is on a line of a text file;
- ``<file>: <expected>, <found>`` where it is in a file without one (HDF5, a folder, a whole
  file, a file that is missing or cannot be written);
- ``<option>: <expected>, <found>`` for a command-line value (``--fps``, ``-o``, …);
- ``<parameter>: <expected>, <found>`` for a library argument (``weights``, ``auto_degree``):
  the library names its own parameters, and the CLI turns a parameter it maps to a flag into
  that flag (``InputError.as_option``), so a library caller is never told about ``--weights``;

and the CLI prints it after ``ERROR ``.
"""

from __future__ import annotations

import os


class InputError(ValueError):
    """Bad input: carries the file (or the command-line option), the line (when there is one),
    what was expected and what was found."""

    def __init__(
        self,
        file: str | os.PathLike | None,
        line: int | None,
        expected: str,
        found: str | None = None,
        *,
        option: str | None = None,
        param: str | None = None,
    ) -> None:
        self.file = str(file) if file is not None else None
        self.line = line if file is not None else None
        self.option = option if option is not None else param
        self.param = param
        self.expected = expected
        self.found = found
        # "<input>" only for library callers that re-raise naming the file (e.g. the graph
        # command for a matrix handed to build_graph); the CLI never prints it.
        where = self.file if self.file is not None else (self.option or "<input>")
        if self.line is not None:
            where = f"{where}:{self.line}"
        msg = expected if found is None else f"{expected}, {found}"
        super().__init__(f"{where}: {msg}")

    @classmethod
    def of_option(cls, option: str, expected: str, found: str | None = None) -> InputError:
        """A bad command-line value: ``<option>: <expected>, <found>``."""
        return cls(None, None, expected, found, option=option)

    @classmethod
    def of_param(cls, param: str, expected: str, found: str | None = None) -> InputError:
        """A bad library argument: ``<parameter>: <expected>, <found>``."""
        return cls(None, None, expected, found, param=param)

    def as_option(self, flags: dict[str, str]) -> InputError:
        """This error with its parameter named as the command-line flag ``flags[param]``."""
        if self.param is None or self.param not in flags:
            return self
        return InputError.of_option(flags[self.param], self.expected, self.found)


def shorten(text: str, limit: int = 60) -> str:
    """Quote a found token for an error message without dumping a whole binary file."""
    text = text.replace("\r", "\\r").replace("\x00", "\\0")
    if len(text) > limit:
        text = text[: limit - 3] + "..."
    return repr(text)
