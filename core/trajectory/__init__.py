"""Reference trajectories: the thesis' formula shapes and time-parameterized paths."""

from core.trajectory.reference import Reference, ReferenceSample
from core.trajectory.shapes import SHAPES, circle, line, make_shape, rose, snail

__all__ = [
    "SHAPES",
    "Reference",
    "ReferenceSample",
    "circle",
    "line",
    "make_shape",
    "rose",
    "snail",
]
