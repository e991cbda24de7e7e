"""highD in, SUMO files out: the highD reader, the network builder and the scenario converter.

May import: :mod:`hdsumo.common`, :mod:`hdsumo.datatypes`, :mod:`hdsumo.sim`.
"""
