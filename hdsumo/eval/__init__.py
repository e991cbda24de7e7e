"""Evaluation: what to evaluate (``plan``: ``EvalConfig``, seeds, egos; ``options``: the CLI's), episodes
of policies and of the Human baseline on test recordings (``evaluate``, ``tasks``, ``human``), the one
episode row (``episodes``), metrics as pure functions of traces and episode tables (``metrics``), the
realism score (``realism``) and the results folder's files (``results``).

May import: :mod:`hdsumo.common`, :mod:`hdsumo.datatypes`, :mod:`hdsumo.sim`, :mod:`hdsumo.converters`,
:mod:`hdsumo.env`, :mod:`hdsumo.data`, :mod:`hdsumo.agents`.
"""
