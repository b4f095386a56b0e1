"""A lower bound of the free path length between a cell and a goal point, from a Dijkstra on
the corners of the grid (Hybrid A*'s 2-D obstacle heuristic).

Why corners: a free curve may touch an obstacle, so the shortest one hugs corners of blocked
cells, which a path between cell centres must pass half a cell off. Let F be the union of the
free closed cells. A shortest curve in F from p to q is a polyline p, v1, ..., vk, q whose bends
vi are corners of F, so lattice points (integer cell coordinates).

The graph: nodes are the lattice points; 16 moves of cost 1, √2 and √5 cells. An axis move is
allowed when one of its two adjacent cells is free (the edge lies in F), a diagonal when the cell
it crosses is free, a (2, 1) move when both cells it crosses are free. Its distances are a
norm N (the 16-direction gauge), at most ``LATTICE_RATIO`` times the Euclidean length, and
monotone on each quadrant (its unit ball is symmetric about both axes).

Staircase lemma: a straight segment in F between two lattice points a, b has a graph path of
cost N(b - a). By the lattice's symmetries let the segment run toward +x with slope s in
[0, 1], y(x) its height. The path through (x, ⌊y(x)⌋) for each integer x steps up 0 or 1 per
column; column x's cell in row ⌊y(x)⌋ is crossed by the segment, so free, so that column's axis
edge or diagonal is allowed. For s ≤ ½ no two up-steps are adjacent and the first step is flat:
each up-step joins the flat step before it into a (2, 1) move across the two crossed cells.
For s ≥ ½ no two flat steps are adjacent and the last step is up: each flat step joins the
up-step after it. Either way the cost is the optimal 16-move cost of b - a, i.e. N(b - a).

Ends: for a segment from lattice point v to a point p in cell (X, Y) (same frame) the path to
(X, ⌊y(X)⌋) costs at most N(p - v) + 1 (monotone N; for s ≥ ½ one flat step may stay alone),
and that point is a corner of p's cell or of the cell below, which the segment crosses, so one
more edge (cost 1) reaches a corner of p's cell: 2 per end. A segment p → q with no bend starts
its staircase at a corner of p's cell (the first integer column after p) and pays at most √2
for a lone first step, 1 for a lone last one and 1 to reach q's cell: 2 + √2. So some corner of
p's cell lies within N-cost ``LATTICE_RATIO·|curve| + END_SLACK_CELLS`` of a corner of q's cell,
and ``(min over p's corners of D - END_SLACK_CELLS) / LATTICE_RATIO`` never exceeds the length
of a free curve from anywhere in p's cell to q (D: graph distance from the goal cell's corners).

Implementation: the A* kernel's Dijkstra on a grid of half-cell nodes (corners at even
indices, cell centres at odd ones, edge midpoints between), so the move rules above become
"the nodes swept are free".
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from core.planning.astar import MoveTable, distance_field_cells

#: N / Euclidean at worst: between two neighbouring 16-move directions, atan(1/2) apart, a
#: vector is at most 1/cos(atan(1/2) / 2) shorter than its two-direction decomposition
LATTICE_RATIO = 1.0 / math.cos(0.5 * math.atan(0.5))
#: the graph cost the ends of a curve may add (see the module docstring): 2 per end
END_SLACK_CELLS = 4.0


def _half_cell_moves() -> MoveTable:
    """The 16 lattice moves in half-cell units, each with the half-cell nodes it sweeps."""
    moves, costs, sweeps = [], [], []
    for sx in (-1, 1):
        for sy in (-1, 1):
            for dx, dy, sweep in (
                (2, 2, [(1, 1)]),
                (4, 2, [(1, 1), (3, 1)]),
                (2, 4, [(1, 1), (1, 3)]),
            ):
                moves.append((sx * dx, sy * dy))
                costs.append(math.hypot(dx, dy) / 2)
                sweeps.append([(sx * a, sy * b) for a, b in sweep])
    for dx, dy in ((2, 0), (-2, 0), (0, 2), (0, -2)):
        moves.append((dx, dy))
        costs.append(1.0)
        sweeps.append([(dx // 2, dy // 2)])
    return MoveTable(moves, costs, sweeps)


def half_cell_grid(blocked: NDArray[np.uint8]) -> NDArray[np.uint8]:
    """(2 ny + 1, 2 nx + 1) nodes: a cell centre is blocked as its cell, an edge midpoint when
    both cells beside it are, a corner when all four around it are (off the map: blocked)."""
    b = np.pad(np.asarray(blocked, dtype=bool), 1, constant_values=True)
    ny, nx = blocked.shape
    z = np.ones((2 * ny + 1, 2 * nx + 1), dtype=np.uint8)
    z[1::2, 1::2] = b[1:-1, 1:-1]
    z[0::2, 1::2] = b[:-1, 1:-1] & b[1:, 1:-1]
    z[1::2, 0::2] = b[1:-1, :-1] & b[1:-1, 1:]
    z[0::2, 0::2] = b[:-1, :-1] & b[:-1, 1:] & b[1:, :-1] & b[1:, 1:]
    return z


def lower_bound_cells(blocked: NDArray[np.uint8], goal_cell: int) -> NDArray[np.float64]:
    """(ny, nx): a lower bound (cells) of the length of any free curve from a point of each
    cell to any point of the goal cell (flat index); inf where no corner of the cell is joined
    to the goal's (see the module docstring for the proof)."""
    ny, nx = blocked.shape
    gx, gy = goal_cell % nx, goal_cell // nx
    w = 2 * nx + 1
    sources = [(2 * gy + j) * w + 2 * gx + i for j in (0, 2) for i in (0, 2)]
    d = distance_field_cells(half_cell_grid(blocked), sources, _half_cell_moves())[0::2, 0::2]
    corner_min = np.minimum(np.minimum(d[:-1, :-1], d[:-1, 1:]), np.minimum(d[1:, :-1], d[1:, 1:]))
    return np.maximum(corner_min - END_SLACK_CELLS, 0.0) / LATTICE_RATIO
