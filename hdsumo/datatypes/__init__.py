"""The data model, pure and typed: a converted scenario and recording ids (``scenario``), its road (``Road``
in ``geometry``: the road frame), the road-frame log of every recorded vehicle and ``Others``, the one state
type of the vehicles around an ego (``road_log``), and the point-mass dynamics with its inverse.

May import: :mod:`hdsumo.common`. No SUMO, no torch.
"""
