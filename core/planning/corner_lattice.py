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

Implementation: a Dijkstra on a grid of half-cell nodes (corners at even indices, cell
centres at odd ones, edge midpoints between), so the move rules above become "the nodes swept
are free". It runs on the radix heap of the JPS search (:mod:`core.planning._radix`), without
decrease-key, with the closed flag in each node's byte: 24 ms instead of the binary-heap A*
kernel's 61 ms on the inflated warehouse map (a million nodes), the same distances to the bit,
and a goal the console has not planned to before pays it twice (once per inflation).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from core.planning._jit import KERNEL
from core.planning._radix import USED, Queue, grow_radix, new_radix, radix_pop, radix_push
from core.planning.astar import MoveTable
from core.planning.jps import key_scale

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


#: node byte bits of the Dijkstra: the node is blocked; it is closed (its distance final)
_BLOCKED, _CLOSED = 1, 2
#: the border of blocked nodes around the lattice: the longest move reaches 4 nodes away
_PAD = 4


@njit(**KERNEL)
def _dijkstra(
    z: NDArray[np.uint8],
    dist: NDArray[np.float64],
    moves: NDArray[np.int64],
    costs: NDArray[np.float64],
    sweep_ptr: NDArray[np.int64],
    sweeps: NDArray[np.int64],
    q: Queue,
    scale: float,
) -> bool:
    """Settle nodes from the queue until it is empty (``False``) or might overflow during the
    next expansion (``True``: grow it and call again). ``z``, ``dist``: the padded lattice,
    flat; ``moves`` and ``sweeps``: flat offsets (``sweep_ptr[m]:sweep_ptr[m + 1]`` are move
    m's)."""
    rq = q[4]
    capacity = q[0].shape[0]
    n_moves = moves.shape[0]
    while rq[USED] + n_moves + 1 <= capacity:
        u, g = radix_pop(q)
        if u < 0:
            return False
        if z[u] & _CLOSED:  # a stale entry: settled at a lower cost
            continue
        z[u] |= _CLOSED
        for m in range(n_moves):
            v = u + moves[m]
            if z[v]:  # blocked or settled
                continue
            free = True
            for k in range(sweep_ptr[m], sweep_ptr[m + 1]):
                if z[u + sweeps[k]] & _BLOCKED:
                    free = False
                    break
            ng = g + costs[m]
            if free and ng < dist[v] - 1e-9 * (1.0 + ng):
                dist[v] = ng
                radix_push(q, int(ng * scale + 0.5), v, ng)
    return True


def lattice_distances(nodes: NDArray[np.uint8], sources: list[int]) -> NDArray[np.float64]:
    """Shortest cost (cells) from the sources (flat indices) to every node of the half-cell
    lattice ``nodes`` (nonzero: blocked) under the 20 lattice moves; inf where none reaches."""
    h, w = nodes.shape
    wp = w + 2 * _PAD
    z = np.full((h + 2 * _PAD, wp), _BLOCKED, dtype=np.uint8)
    z[_PAD : _PAD + h, _PAD : _PAD + w] = np.asarray(nodes) != 0
    table = _half_cell_moves()
    moves = table.dy * wp + table.dx
    sweeps = table.sweep_dy * wp + table.sweep_dx
    dist = np.full(z.size, np.inf)
    flat = z.reshape(-1)
    scale = key_scale(wp, z.shape[0])
    q = new_radix(4096)
    for s in sources:
        node = (s // w + _PAD) * wp + s % w + _PAD
        dist[node] = 0.0
        radix_push(q, 0, node, 0.0)
    while _dijkstra(flat, dist, moves, table.cost, table.sweep_ptr, sweeps, q, scale):
        q = grow_radix(q)
    # the queue ran empty, so every node given a distance was settled with it
    return dist.reshape(z.shape)[_PAD : _PAD + h, _PAD : _PAD + w]


def lower_bound_cells(blocked: NDArray[np.uint8], goal_cell: int) -> NDArray[np.float64]:
    """(ny, nx): a lower bound (cells) of the length of any free curve from a point of each
    cell to any point of the goal cell (flat index); inf where no corner of the cell is joined
    to the goal's (see the module docstring for the proof)."""
    ny, nx = blocked.shape
    gx, gy = goal_cell % nx, goal_cell // nx
    w = 2 * nx + 1
    sources = [(2 * gy + j) * w + 2 * gx + i for j in (0, 2) for i in (0, 2)]
    d = lattice_distances(half_cell_grid(blocked), sources)[0::2, 0::2]
    corner_min = np.minimum(np.minimum(d[:-1, :-1], d[:-1, 1:]), np.minimum(d[1:, :-1], d[1:, 1:]))
    return np.maximum(corner_min - END_SLACK_CELLS, 0.0) / LATTICE_RATIO
