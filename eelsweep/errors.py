"""Every error eelsweep raises on purpose, under one base.

Each layer has its own class, named for what was wrong, and all derive from
:class:`EelsweepError`, so a caller (the command line, a notebook, a batch script) can
catch one class to tell "eelsweep refused this, and says why in one line" from a bug.
Errors about a value someone gave are also ``ValueError``s; errors of a run that could
not be carried out are also ``RuntimeError``s. The command line exits with
``exit_code``: 2 for input it cannot use, 1 for a run that failed.

The classes live here, in one place; their modules re-export them, so
``eelsweep.design.DesignError`` and ``eelsweep.errors.DesignError`` are the same class.
"""

from __future__ import annotations

from pathlib import Path

__all__ = [
    "EelsweepError", "InputError", "DesignError", "GaitError", "SimulationError", "ControlError", "TaskError",
    "MetricsError", "SpecError",
    "OptionError", "DocBlockError", "SweepError", "SweepInputError", "DamagedFile", "ReproduceError",
]


class EelsweepError(Exception):
    """Base of every error eelsweep raises on purpose; the message is one line."""

    exit_code = 1


class InputError(EelsweepError, ValueError):
    """A value someone gave cannot be used; the message names it and the fix."""

    exit_code = 2


class DesignError(InputError):
    """An invalid design parameter; the message names the field and the fix."""


class GaitError(InputError):
    """An invalid gait or schedule parameter; the message names the field."""


class SimulationError(InputError):
    """Invalid arguments to :func:`~eelsweep.simulate.simulate`; the message names the argument."""


class ControlError(InputError):
    """An invalid controller parameter (:mod:`eelsweep.control`); the message names the field."""


class TaskError(InputError):
    """An invalid task or course (:mod:`eelsweep.tasks`, :mod:`eelsweep.course`); the message names the field."""


class MetricsError(InputError):
    """Invalid arguments to a metrics function; the message names the argument."""


class OptionError(InputError):
    """A bad command-line option; reported as one line with exit code 2."""


class DocBlockError(InputError):
    """A document's generated blocks do not match what the command produces."""


class SpecError(InputError):
    """An invalid spec (sweep, optimisation, sensitivity, task); the message names the field.

    Attributes
    ----------
    path : str or None
        Where in the spec the error is, as written in the message (``base.dt``,
        ``axes[1].values``), when it is one field.
    case_index : int or None
        The case (grid order) the error was found in, when it is a case's.
    duplicate_of : int or None
        For two cases with identical inputs, the earlier one (``case_index`` is the later).
    """

    def __init__(self, message: str, *, path: str | None = None, case_index: int | None = None,
                 duplicate_of: int | None = None):
        super().__init__(message)
        self.path = path
        self.case_index = case_index
        self.duplicate_of = duplicate_of


class SweepError(EelsweepError, RuntimeError):
    """A run cannot be carried out or read as asked (directory in use, scheduler gone, ...)."""


class SweepInputError(SweepError):
    """What was asked cannot work (an unusable ``--out``, ``--jobs`` or ``--scheduler``,
    a sweep that does not fit in memory): the command line exits with 2."""

    exit_code = 2


class DamagedFile(SweepError):
    """A file of a results directory that cannot be read; ``path`` names it."""

    def __init__(self, path: Path, reason: str, *, meta_dir: str = "_eelsweep"):
        self.path = Path(path)
        self.reason = reason
        super().__init__(f"{self.path}: unreadable ({reason}); rerun the same eelsweep run or optimize command "
                         f"to move it to {self.path.parent / meta_dir / 'quarantine'} and run its cases again")


class ReproduceError(EelsweepError, RuntimeError):
    """The paper's reproduction cannot run as asked; the message says what to change."""
