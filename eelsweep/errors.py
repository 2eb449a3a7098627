"""The base classes of every error eelsweep raises on purpose.

Each layer defines its own error, named for what was wrong, in its own module, and all
derive from :class:`EelsweepError`, so a caller (the command line, a notebook, a batch
script) can catch one class to tell "eelsweep refused this, and says why in one line"
from a bug. Errors about a value someone gave derive from :class:`InputError` (a
``ValueError``); errors of a run that could not be carried out are also
``RuntimeError``s. The command line exits with ``exit_code``: 2 for input it cannot
use, 1 for a run that failed.

=========================================  ====================================  =====
class                                      raised for                            exit
=========================================  ====================================  =====
``design.DesignError``                     a design parameter                    2
``gait.GaitError``                         a gait or schedule parameter          2
``simulate.SimulationError``               an argument of ``simulate``           2
``control.ControlError``                   a controller parameter                2
``course.TaskError``                       a task, course or task parameter      2
``metrics.MetricsError``                   an argument of a metrics function     2
``sweep.params.SpecError``                 a field of a spec (``problem``,       2
                                           ``path``, ``case_index`` as fields)
``cli.simulate.OptionError``               a command-line option                 2
``docblocks.DocBlockError``                a document's generated blocks         2
``sweep.store.SweepInputError``            an unusable ``--out``/``--jobs``/...  2
``sweep.store.ForeignFile``                a result file of another spec         2
``sweep.store.ResultsNotFound``            a results directory that is missing   2
                                           (also a ``FileNotFoundError``)
``sweep.store.SweepError``                 a run that cannot go on               1
``sweep.store.DamagedFile``                an unreadable results file            1
``paper.OverrideError``                    a ``reproduce --set``/``--layout``    2
                                           override (also a ``ReproduceError``)
``paper.ReproduceError``                   the paper pipeline as asked           1
=========================================  ====================================  =====

The classes live beside the code that raises them (so a table's ``error`` column keeps
naming them as ``eelsweep.design.DesignError``; ``MetricsError`` is defined below
``metrics``, in ``circlefit``, and keeps that name); only the bases live here, with
:func:`suggest`, the "did you mean" every layer's unknown-name message ends with.
"""

from __future__ import annotations

import difflib

__all__ = ["EelsweepError", "InputError", "suggest"]


class EelsweepError(Exception):
    """Base of every error eelsweep raises on purpose; the message is one line."""

    exit_code = 1


class InputError(EelsweepError, ValueError):
    """A value someone gave cannot be used; the message names it and the fix."""

    exit_code = 2


def suggest(name: str, candidates) -> str:
    """``"; did you mean 'x'?"`` for the closest candidate, or an empty string: the tail
    of every "unknown name" message, at every layer."""
    close = difflib.get_close_matches(name, list(candidates), n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""
