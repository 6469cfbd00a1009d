"""Errors that reach a person: each carries a one-line message fit for a CLI or a dialog."""


class HKSError(Exception):
    """Base of every error hks-viewer reports to a user (never shown as a traceback)."""


class MeshError(HKSError, ValueError):
    """The input file or its geometry cannot be used (unreadable, no faces, NaN coordinates...)."""


class SolverError(HKSError, RuntimeError):
    """The eigensolver failed or its result did not pass the residual / completeness checks."""


class Cancelled(HKSError):
    """The user cancelled a long computation."""
