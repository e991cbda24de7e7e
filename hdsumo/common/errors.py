"""The errors that more than one layer raises, defined below all of them.

Each is re-exported where 0.2 defined it (``hdsumo.eval.results.EvaluationError``), so that ``except``
clauses written then still catch it.
"""

from __future__ import annotations


class EvaluationError(RuntimeError):
    """The evaluation cannot run (bad policies, a results folder made with other settings, a dead worker)."""


class ResultsError(EvaluationError):
    """A file of a results folder is damaged; the message names it (and the line)."""
