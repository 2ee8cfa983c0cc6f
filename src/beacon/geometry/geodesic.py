"""Geodesic distances on a traversable BEV map (docs/geometry.md).

8-connected moves between traversable cells: orthogonal steps cost ``cell_m``, diagonal steps ``cell_m·√2``,
and a diagonal step is allowed only when both orthogonal neighbours it passes are traversable (no corner
cutting). Exact shortest paths by Dijkstra (scipy's C implementation) on the cell graph.
"""

from __future__ import annotations

import math
from collections import OrderedDict

import numpy as np
import torch
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import dijkstra

# (di, dj, is_diagonal) for the four moves that, with their reverses, make up the 8-neighbourhood.
_MOVES = ((0, 1, False), (1, 0, False), (1, 1, True), (1, -1, True))


def _as_numpy_bool(traversable: torch.Tensor | np.ndarray) -> np.ndarray:
    array = traversable.detach().cpu().numpy() if isinstance(traversable, torch.Tensor) else np.asarray(traversable)
    return array.astype(bool, copy=False)


def cell_graph(traversable: np.ndarray, cell_m: float) -> coo_matrix:
    """Sparse symmetric adjacency over the H·W cells of a (H, W) bool map, weights in metres."""
    height, width = traversable.shape
    index = np.arange(height * width).reshape(height, width)
    rows, cols, weights = [], [], []
    for di, dj, diagonal in _MOVES:
        # Cells a = (i, j) and b = (i + di, j + dj) with both inside the map.
        i0, i1 = 0, height - di
        j0, j1 = max(0, -dj), width - max(0, dj)
        a = (slice(i0, i1), slice(j0, j1))
        b = (slice(i0 + di, i1 + di), slice(j0 + dj, j1 + dj))
        ok = traversable[a] & traversable[b]
        if diagonal:  # both orthogonal neighbours: (i + di, j) and (i, j + dj)
            ok &= traversable[slice(i0 + di, i1 + di), slice(j0, j1)]
            ok &= traversable[slice(i0, i1), slice(j0 + dj, j1 + dj)]
        rows.append(index[a][ok])
        cols.append(index[b][ok])
        weights.append(np.full(int(ok.sum()), cell_m * (math.sqrt(2.0) if diagonal else 1.0)))
    r, c, w = np.concatenate(rows), np.concatenate(cols), np.concatenate(weights)
    n = height * width
    return coo_matrix((np.concatenate([w, w]), (np.concatenate([r, c]), np.concatenate([c, r]))), shape=(n, n))


_GRAPHS: OrderedDict[tuple, csr_matrix] = OrderedDict()
_GRAPHS_KEPT = 8  # the maps asked about again and again (a scene's world map while its episodes are drawn)


def _graph(traversable: np.ndarray, cell_m: float) -> csr_matrix:
    """:func:`cell_graph` as CSR, remembered for the last few maps (keyed by their content)."""
    key = (traversable.shape, cell_m, np.packbits(traversable).tobytes())
    if key not in _GRAPHS:
        _GRAPHS[key] = cell_graph(traversable, cell_m).tocsr()
        while len(_GRAPHS) > _GRAPHS_KEPT:
            _GRAPHS.popitem(last=False)
    _GRAPHS.move_to_end(key)
    return _GRAPHS[key]


def geodesic_distance(
    traversable: torch.Tensor | np.ndarray,
    source_ij: torch.Tensor | np.ndarray,
    cell_m: float,
    limit_m: float = math.inf,
) -> torch.Tensor:
    """Geodesic distance in metres from source cells.

    traversable (G, G) bool with source_ij (2,) -> (G, G); with source_ij (K, 2) -> (K, G, G) on one map;
    traversable (K, G, G) with source_ij (K, 2) -> (K, G, G), one source per map.
    inf where unreachable or non-traversable; a non-traversable source gives inf everywhere. With ``limit_m`` the
    search stops there: cells further than that are inf too, the nearer ones unchanged.
    """
    maps = _as_numpy_bool(traversable)
    sources = np.asarray(source_ij.detach().cpu() if isinstance(source_ij, torch.Tensor) else source_ij)
    sources = sources.astype(np.int64)
    single = sources.ndim == 1
    sources = sources.reshape(-1, 2)
    if maps.ndim == 2:
        out = _distances_on_map(maps, sources, cell_m, limit_m)
    elif maps.ndim == 3:
        if maps.shape[0] != sources.shape[0]:
            raise ValueError(f"{maps.shape[0]} maps need as many sources, got {sources.shape[0]}")
        out = np.stack([_distances_on_map(m, s[None], cell_m, limit_m)[0] for m, s in zip(maps, sources, strict=True)])
    else:
        raise ValueError(f"traversable must be (G, G) or (K, G, G), got {maps.shape}")
    result = torch.from_numpy(out.astype(np.float32))
    return result[0] if single and maps.ndim == 2 else result


def _distances_on_map(traversable: np.ndarray, sources: np.ndarray, cell_m: float, limit_m: float) -> np.ndarray:
    """(H, W) bool, (K, 2) long -> (K, H, W) float64 distances."""
    height, width = traversable.shape
    inside = (sources[:, 0] >= 0) & (sources[:, 0] < height) & (sources[:, 1] >= 0) & (sources[:, 1] < width)
    if not inside.all():
        raise ValueError(f"source cells {sources[~inside].tolist()} lie outside the {height}×{width} map")
    out = np.full((sources.shape[0], height, width), np.inf)
    usable = traversable[sources[:, 0], sources[:, 1]]
    if usable.any():
        flat_sources = sources[usable, 0] * width + sources[usable, 1]
        # The graph holds both directions of every move, so a directed search is the undirected one without the
        # conversion scipy makes for directed=False on every call.
        distances = dijkstra(_graph(traversable, cell_m), directed=True, indices=flat_sources, limit=limit_m)
        out[usable] = distances.reshape(-1, height, width)
    out[:, ~traversable] = np.inf
    return out


_NEIGHBOURS = ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1))


def descend(distance: np.ndarray, start_ij: tuple[int, int], max_steps: int | None = None) -> list[tuple[int, int]]:
    """Cells visited following the steepest descent of a distance field (G, G) from ``start_ij`` towards its
    source: a shortest path when ``distance`` comes from :func:`geodesic_distance`. Stops at the source, at a
    local minimum, or after ``max_steps`` steps; the start cell is included."""
    i, j = start_ij
    path = [(i, j)]
    steps = max_steps if max_steps is not None else distance.size
    height, width = distance.shape
    for _ in range(steps):
        best = (distance[i, j], i, j)
        for di, dj in _NEIGHBOURS:
            ni, nj = i + di, j + dj
            if 0 <= ni < height and 0 <= nj < width and distance[ni, nj] < best[0]:
                best = (distance[ni, nj], ni, nj)
        if (best[1], best[2]) == (i, j):
            break
        i, j = best[1], best[2]
        path.append((i, j))
    return path
