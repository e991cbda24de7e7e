"""The data model, pure and typed: a converted scenario (``Scenario``), its road (``Road``: the road frame),
the road-frame log of every recorded vehicle, and the point-mass dynamics with its inverse.

May import: :mod:`hdsumo.common`. No SUMO, no torch.
"""
