"""Imitation-learning drivers over one shared policy interface.

Importing this package registers the five algorithms (``bc``, ``mdn-bc``, ``gan``, ``gail``, ``air-gail``)
in :data:`hdsumo.agents.common.POLICIES` and :data:`hdsumo.agents.train.TRAINERS`.
"""

from hdsumo.agents import air_gail, bc, gail, gan, mdn  # noqa: F401
