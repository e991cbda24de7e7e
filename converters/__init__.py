"""highD in, SUMO files out: the highD reader and writer (``highd``) with its format (``highd_format``) and
checks (``highd_checks``), the network builder (``network``) and the scenario converter (``scenario``).

May import: :mod:`hdsumo.common`, :mod:`hdsumo.datatypes`, :mod:`hdsumo.sim`.
"""
