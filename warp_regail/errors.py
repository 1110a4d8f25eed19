"""Errors the command line prints as one line: bad input a user can fix, and a multi-process run that stopped early."""


class InputError(ValueError):
    """Bad input from outside the program: a file, a name, a shape, a flag value."""


class CharacterError(InputError):
    """A character file is malformed or outside the supported MJCF subset. `problems` lists every problem
    found in the file (one 'file:line: <element>: what' string each); the message is a summary line then
    one problem per line."""

    def __init__(self, message: str, problems: list | None = None):
        super().__init__(message)
        self.problems = list(problems) if problems else [message]


class RunStopped(RuntimeError):
    """A multi-process run ended early: a rank failed (its own output says why) or a signal stopped the ranks."""


USER_ERRORS = (InputError, FileNotFoundError, PermissionError, IsADirectoryError, RunStopped)
