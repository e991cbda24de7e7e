"""Imitation-learning drivers over one shared policy interface (:mod:`hdsumo.agents.common`; torch pieces in
``nets``), one module per algorithm, and their training (``train`` with ``train_options`` and
``validation``).

The algorithms and their ``--algo`` names are listed in :mod:`hdsumo.agents.registry`; importing this package
imports none of them.

May import: :mod:`hdsumo.common`, :mod:`hdsumo.datatypes`, :mod:`hdsumo.sim`, :mod:`hdsumo.converters`,
:mod:`hdsumo.env`, :mod:`hdsumo.data`.
"""
