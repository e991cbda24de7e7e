"""Imitation-learning drivers over one shared policy interface (see the agents issue)."""
