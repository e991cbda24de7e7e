"""Data for learning: the expert pairs (``dataset``), the built-in recordings and their generator
(``builtin``, ``synth``, ``conversion``), and the backends that spread such work over processes or a Ray
cluster.

May import: :mod:`hdsumo.common`, :mod:`hdsumo.datatypes`, :mod:`hdsumo.sim`, :mod:`hdsumo.converters`,
:mod:`hdsumo.env`.
"""
