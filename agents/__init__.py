"""Imitation-learning drivers over one shared policy interface.

Importing this package registers the five algorithms (``bc``, ``mdn-bc``, ``gan``, ``gail``, ``air-gail``)
in :data:`hdsumo.agents.common.POLICIES` and :data:`hdsumo.agents.train.TRAINERS`, and the untrained
constant-velocity reference (``constant-velocity``, the realism score's floor) in the former.
"""

from hdsumo.agents import air_gail, bc, constant, gail, gan, mdn  # noqa: F401
