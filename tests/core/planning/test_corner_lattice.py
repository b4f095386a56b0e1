"""The corner lattice's Dijkstra (Hybrid A*'s 2-D heuristic) against SciPy's Dijkstra on the
same graph, built independently from the move rules."""

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from core.planning.corner_lattice import _half_cell_moves, half_cell_grid, lattice_distances


def _scipy_distances(nodes: np.ndarray, sources: list[int]) -> np.ndarray:
    """The lattice's graph as a sparse matrix: an edge u → v for each move whose target and
    swept nodes are inside and free (u itself may be blocked, as a source may be)."""
    h, w = nodes.shape
    table = _half_cell_moves()
    rows, cols, costs = [], [], []
    for m in range(len(table.dx)):
        sweep = range(table.sweep_ptr[m], table.sweep_ptr[m + 1])
        for y in range(h):
            for x in range(w):
                tx, ty = x + table.dx[m], y + table.dy[m]
                if not (0 <= tx < w and 0 <= ty < h) or nodes[ty, tx]:
                    continue
                cells = [(x + table.sweep_dx[k], y + table.sweep_dy[k]) for k in sweep]
                if any(not (0 <= cx < w and 0 <= cy < h) or nodes[cy, cx] for cx, cy in cells):
                    continue
                rows.append(y * w + x)
                cols.append(ty * w + tx)
                costs.append(table.cost[m])
    graph = coo_matrix((costs, (rows, cols)), shape=(h * w, h * w)).tocsr()
    return dijkstra(graph, indices=sources, min_only=True).reshape(h, w)


@pytest.mark.parametrize("seed", range(12))
def test_distances_equal_scipys_dijkstra_on_random_lattices(seed: int) -> None:
    rng = np.random.default_rng(seed)
    ny, nx = (int(v) for v in rng.integers(3, 14, 2))
    nodes = half_cell_grid((rng.random((ny, nx)) < rng.uniform(0.0, 0.45)).astype(np.uint8))
    sources = [int(s) for s in rng.integers(0, nodes.size, int(rng.integers(1, 4)))]
    ours = lattice_distances(nodes, sources)
    ref = _scipy_distances(nodes, sources)
    assert np.array_equal(np.isinf(ours), np.isinf(ref))
    finite = np.isfinite(ref)
    np.testing.assert_allclose(ours[finite], ref[finite], rtol=1e-12, atol=1e-12)


def test_a_walled_off_lattice_is_reached_nowhere_but_at_its_source() -> None:
    nodes = np.ones((5, 5), dtype=np.uint8)
    nodes[2, 2] = 0
    ours = lattice_distances(nodes, [12])
    assert ours[2, 2] == 0.0 and np.isinf(np.delete(ours.ravel(), 12)).all()
