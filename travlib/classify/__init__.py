"""Traversability and turnability classifiers (paper, Sec. III-C): models, training, evaluation.

Public API (growing): :class:`TraversabilityNet`, the paper's CNN.
"""

from ._net import TraversabilityNet

__all__ = ["TraversabilityNet"]
