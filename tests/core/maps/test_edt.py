"""The numba distance transform: bit for bit SciPy's exact EDT, and brute force on small grids."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy import ndimage

from core.maps.edt import distance_cells


def masks(side: int, one_in: int) -> st.SearchStrategy[np.ndarray]:
    """Boolean grids up to ``side`` a side, about one cell in ``one_in`` True."""
    shapes = st.tuples(st.integers(1, side), st.integers(1, side))
    return arrays(np.bool_, shapes, elements=st.sampled_from([False] * (one_in - 1) + [True]))


@settings(max_examples=150, deadline=None)
@given(mask=masks(40, 10))
def test_equals_scipys_exact_transform_to_the_last_bit(mask: np.ndarray) -> None:
    ours = distance_cells(mask)
    if mask.any():
        assert np.array_equal(ours, ndimage.distance_transform_edt(~mask))
    else:  # SciPy measures from a cell off the grid here; there is nothing to measure to
        assert np.isinf(ours).all()


@settings(max_examples=60, deadline=None)
@given(mask=masks(12, 6))
def test_equals_the_nearest_target_by_brute_force(mask: np.ndarray) -> None:
    ys, xs = np.nonzero(mask)
    gy, gx = np.mgrid[: mask.shape[0], : mask.shape[1]]
    if len(xs):
        d2 = (gx[..., None] - xs) ** 2 + (gy[..., None] - ys) ** 2
        expected = np.sqrt(d2.min(axis=-1).astype(np.float64))
    else:
        expected = np.full(mask.shape, np.inf)
    assert np.array_equal(distance_cells(mask), expected)


def test_a_single_target_in_a_long_row_and_a_long_column() -> None:
    row = np.zeros((1, 7), dtype=bool)
    row[0, 2] = True
    assert distance_cells(row).tolist() == [[2.0, 1.0, 0.0, 1.0, 2.0, 3.0, 4.0]]
    assert distance_cells(row.T).ravel().tolist() == [2.0, 1.0, 0.0, 1.0, 2.0, 3.0, 4.0]


def test_a_row_without_targets_takes_its_distances_from_the_other_rows() -> None:
    mask = np.zeros((3, 3), dtype=bool)
    mask[0, 0] = True  # rows 1 and 2 have no target of their own
    expected = np.sqrt([[0, 1, 4], [1, 2, 5], [4, 5, 8]])
    assert np.array_equal(distance_cells(mask), expected)


def test_a_mask_that_is_not_two_dimensional_is_refused() -> None:
    with pytest.raises(ValueError, match="2-D mask"):
        distance_cells(np.zeros(5, dtype=bool))
