"""Errors a user sees as one line: what went wrong and where (file, line, port)."""


class PresureError(Exception):
    """Base class: str(err) is the whole one-line message shown to the user."""


class ScanFileError(PresureError):
    """A scan file that cannot be read as points."""

    def __init__(self, path, message, line=None):
        self.path = str(path)
        self.line = line
        where = f"{self.path}:{line}" if line is not None else self.path
        super().__init__(f"{where}: {message}")


class ParameterError(PresureError):
    """A parameter outside what the stage can work with."""


class PipelineError(PresureError):
    """A stage that could not produce a result from the points it was given."""
