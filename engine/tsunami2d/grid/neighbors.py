"""Neighbour search: a cell grid and Verlet lists with a skin, built in O(N).

Contract:
- :func:`build_pairs` returns the half list of disc pairs (i < j, in the current order) whose
  surfaces are closer than ``skin``, in CSR form (``row_start``, ``pair_j``).
- :func:`split_chunks` cuts the discs into one contiguous chunk per thread and lists the pairs
  that join two chunks: the step's fused pass (integrate.scan_step) evaluates those first and
  everything else in one sweep, without atomics and deterministic for any thread count.
- :func:`build_element_candidates` lists, per disc, the elements whose expanded box it is in.
- Discs are re-sorted by cell at each rebuild (:func:`cell_order`): neighbours then sit close in
  memory. The caller permutes its arrays; ``gid`` keeps the original identity.
- Tangential-spring history follows a contact across rebuilds and re-sorts: each new pair is
  looked up in the old list through the permutation (:func:`carry_pair_history`), O(pairs).
The lists stay valid while the largest displacement since the build is below half the skin.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numba as nb
import numpy as np
from numpy.typing import NDArray

from tsunami2d.core import jit  # noqa: F401  (sets the kernel cache before any kernel is defined)

_JIT: dict[str, Any] = {"cache": True, "nogil": True}

F64 = NDArray[np.float64]
I32 = NDArray[np.int32]
I64 = NDArray[np.int64]


class Grid(NamedTuple):
    x0: float
    y0: float
    size: float
    nx: int
    ny: int


def make_grid(x: F64, y: F64, cell: float, extra: tuple[float, float, float, float]) -> Grid:
    """A grid of square cells of side ``cell`` (m) covering the discs and the box ``extra``."""
    xmin = min(float(x.min()), extra[0]) - cell
    ymin = min(float(y.min()), extra[1]) - cell
    xmax = max(float(x.max()), extra[2]) + cell
    ymax = max(float(y.max()), extra[3]) + cell
    nx = max(1, int(np.ceil((xmax - xmin) / cell)))
    ny = max(1, int(np.ceil((ymax - ymin) / cell)))
    # A far-flung disc must not make the grid huge: cap cells at ~4 per disc and enlarge them.
    cap = max(64, 4 * x.size)
    while nx * ny > cap:
        cell *= 1.5
        nx = max(1, int(np.ceil((xmax - xmin) / cell)))
        ny = max(1, int(np.ceil((ymax - ymin) / cell)))
    return Grid(xmin, ymin, cell, nx, ny)


@nb.njit(**_JIT)
def _cell_index(x, y, x0, y0, size, nx, ny):
    n = x.size
    c = np.empty(n, np.int64)
    for i in range(n):
        cx = min(max(int((x[i] - x0) / size), 0), nx - 1)
        cy = min(max(int((y[i] - y0) / size), 0), ny - 1)
        c[i] = cy * nx + cx
    return c


@nb.njit(**_JIT)
def _counting_sort(keys, nkeys):
    start = np.zeros(nkeys + 1, np.int64)
    for k in keys:
        start[k + 1] += 1
    for k in range(nkeys):
        start[k + 1] += start[k]
    fill = start[:-1].copy()
    perm = np.empty(keys.size, np.int64)
    for i in range(keys.size):
        k = keys[i]
        perm[fill[k]] = i
        fill[k] += 1
    return perm, start


def cell_order(x: F64, y: F64, grid: Grid) -> tuple[I64, I64]:
    """Permutation sorting discs by cell (row-major), and the CSR start of each cell after it."""
    c = _cell_index(x, y, grid.x0, grid.y0, grid.size, grid.nx, grid.ny)
    perm, start = _counting_sort(c, grid.nx * grid.ny)
    return perm, start


@nb.njit(parallel=True, **_JIT)
def _pairs_pass(
    x, y, r, cell_start, members, x0, y0, size, nx, ny, skin, counts, row_start, pair_j, fill,
    in_cell_order, buf,
):  # fmt: skip
    # One routine for both passes keeps the count and the fill consistent by construction.
    # The count pass also keeps each row's first buf.shape[1] partners in buf (n, cap): when
    # no row is longer, they are the list, and the fill pass is not needed (build_pairs).
    # With the discs in cell order (members[m] = m), a cell before disc i's own holds only
    # discs j < i, and so do its own cell's first members: they are not visited (the list is
    # the same, in the same order; the pass does about half the work).
    n = x.size
    cap = buf.shape[1]
    for i_ in nb.prange(n):
        i = np.uint64(i_)  # unsigned indices: no negative-index wraparound on each access
        cx = min(max(int((x[i] - x0) / size), 0), nx - 1)
        cy = min(max(int((y[i] - y0) / size), 0), ny - 1)
        own = cy * nx + cx
        k = row_start[i] if fill else 0
        for ddy in range(-1, 2):
            gy = cy + ddy
            if gy < 0 or gy >= ny:
                continue
            for ddx in range(-1, 2):
                gx = cx + ddx
                if gx < 0 or gx >= nx:
                    continue
                c = gy * nx + gx
                m0 = cell_start[c]
                if in_cell_order:
                    if c < own:
                        continue
                    if c == own:
                        m0 = max(m0, i_ + 1)
                for m in range(np.uint64(m0), np.uint64(cell_start[c + 1])):
                    j = np.uint64(members[m])
                    if j <= i:
                        continue
                    dx = x[j] - x[i]
                    dy = y[j] - y[i]
                    lim = r[i] + r[j] + skin
                    if dx * dx + dy * dy < lim * lim:
                        if fill:
                            pair_j[k] = j
                        elif k < cap:
                            buf[i, k] = j
                        k += 1
        if not fill:
            counts[i] = k


@nb.njit(**_JIT)
def _prefix(counts):
    start = np.zeros(counts.size + 1, np.int64)
    for i in range(counts.size):
        start[i + 1] = start[i] + counts[i]
    return start


@nb.njit(**_JIT)
def _compact(counts, buf, row_start, pair_j):
    """The list from the count pass's rows kept in buf, when none is longer than buf's width,
    into arrays the caller allocated. (Allocated here and returned, the arrays led to a
    segfault in a later step of the test suite, not traced; allocated by numpy, as the fill
    pass's are, they do not.)"""
    for i in range(counts.size):
        k0 = row_start[i]
        for m in range(counts[i]):
            pair_j[k0 + m] = buf[i, m]


# The widest row buffer the count pass fills (build_pairs' row_cap): n x 16 int32 at most.
MAX_ROW_CAP = 16


class PairList(NamedTuple):
    row_start: I64
    pair_j: I32


def build_pairs(
    x: F64,
    y: F64,
    r: F64,
    cell_start: I64,
    grid: Grid,
    skin: float,
    perm: I64 | None = None,
    row_cap: int = 0,
) -> PairList:
    """Half Verlet list of discs whose gap is below ``skin`` (m). Discs are sorted by cell, or
    ``perm`` lists them in cell order (the result of :func:`cell_order` when the arrays were
    not permuted). ``row_cap``: the expected longest row (at most MAX_ROW_CAP; 0: unknown).
    If no row is longer, the list is taken from the count pass and the fill pass is skipped
    (the same list; the stepper passes the last build's longest row, plus 2)."""
    n = x.size
    members = np.arange(n, dtype=np.int64) if perm is None else perm
    in_cell_order = perm is None
    counts = np.zeros(n, np.int64)
    dummy_i = np.zeros(1, np.int64)
    dummy_j = np.zeros(1, np.int32)
    cap = row_cap if 0 < row_cap <= MAX_ROW_CAP else 0
    buf = np.empty((n, cap), np.int32)
    g = grid
    _pairs_pass(
        x,
        y,
        r,
        cell_start,
        members,
        g.x0,
        g.y0,
        g.size,
        g.nx,
        g.ny,
        skin,
        counts,
        dummy_i,
        dummy_j,
        False,
        in_cell_order,
        buf,
    )
    row_start = _prefix(counts)
    pair_j = np.empty(int(row_start[-1]), np.int32)
    if cap and n and counts.max() <= cap:
        _compact(counts, buf, row_start, pair_j)
        return PairList(row_start, pair_j)
    _pairs_pass(
        x,
        y,
        r,
        cell_start,
        members,
        g.x0,
        g.y0,
        g.size,
        g.nx,
        g.ny,
        skin,
        counts,
        row_start,
        pair_j,
        True,
        in_cell_order,
        buf,
    )
    return PairList(row_start, pair_j)


class Chunks(NamedTuple):
    """Contiguous chunks of discs for the step's fused pass, and the pairs between them."""

    bounds: I64  # chunk c is discs bounds[c] .. bounds[c+1]-1
    xstart: I64  # chunk c's cross pairs are xk[xstart[c]:xstart[c+1]], in list order
    xk: I64  # pair index of each cross pair (second disc in a later chunk)
    xown: I64  # its row owner
    instart: I64  # inc[instart[c]:instart[c+1]]: the cross pairs whose second disc is in c
    inc: I64  # ... as indices into xk, ascending


def chunk_bounds(row_start: I64, nchunks: int) -> I64:
    """Cut n discs into ``nchunks`` contiguous chunks of about equal work (one unit per disc
    and per listed pair)."""
    n = row_start.size - 1
    work = row_start + np.arange(n + 1)
    cuts = np.searchsorted(work, np.arange(1, nchunks) * (work[-1] / nchunks))
    return np.concatenate(([0], cuts, [n])).astype(np.int64)


@nb.njit(**_JIT)
def _cross_pairs(row_start, pair_j, bounds):
    nch = bounds.size - 1
    count = 0
    for c in range(nch):
        hi = bounds[c + 1]
        for k in range(row_start[bounds[c]], row_start[hi]):
            if pair_j[k] >= hi:
                count += 1
    xk = np.empty(count, np.int64)
    xown = np.empty(count, np.int64)
    target = np.empty(count, np.int64)
    xstart = np.zeros(nch + 1, np.int64)
    q = 0
    for c in range(nch):
        xstart[c] = q
        hi = bounds[c + 1]
        for i in range(bounds[c], hi):
            for k in range(row_start[i], row_start[i + 1]):
                j = pair_j[k]
                if j >= hi:
                    xk[q] = k
                    xown[q] = i
                    target[q] = np.searchsorted(bounds, j, side="right") - 1
                    q += 1
    xstart[nch] = q
    inc, instart = _counting_sort(target, nch)  # stable: ascending within each chunk
    return xstart, xk, xown, instart, inc


def split_chunks(pairs: PairList, nchunks: int) -> Chunks:
    """The chunks of the fused pass (:func:`chunk_bounds`) and the pairs between them, O(pairs).
    One chunk has no cross pairs."""
    bounds = chunk_bounds(pairs.row_start, max(1, nchunks))
    xstart, xk, xown, instart, inc = _cross_pairs(pairs.row_start, pairs.pair_j, bounds)
    return Chunks(bounds, xstart, xk, xown, instart, inc)


@nb.njit(**_JIT)
def _element_cells(boxes, x0, y0, size, nx, ny):
    ne = boxes.shape[0]
    counts = np.zeros(nx * ny + 1, np.int64)
    for pass_ in range(2):
        if pass_ == 1:
            for c in range(nx * ny):
                counts[c + 1] += counts[c]
            items = np.empty(counts[nx * ny], np.int32)
            fill = counts[:-1].copy()
        for e in range(ne):
            ix0 = min(max(int((boxes[e, 0] - x0) / size), 0), nx - 1)
            iy0 = min(max(int((boxes[e, 1] - y0) / size), 0), ny - 1)
            ix1 = min(max(int((boxes[e, 2] - x0) / size), 0), nx - 1)
            iy1 = min(max(int((boxes[e, 3] - y0) / size), 0), ny - 1)
            for gy in range(iy0, iy1 + 1):
                for gx in range(ix0, ix1 + 1):
                    c = gy * nx + gx
                    if pass_ == 0:
                        counts[c + 1] += 1
                    else:
                        items[fill[c]] = e
                        fill[c] += 1
    return counts, items


@nb.njit(parallel=True, **_JIT)
def _candidates_pass(
    x, y, r, boxes, cstart, citems, x0, y0, size, nx, ny, counts, start, elem, fill
):
    n = x.size
    for i in nb.prange(n):
        cx = min(max(int((x[i] - x0) / size), 0), nx - 1)
        cy = min(max(int((y[i] - y0) / size), 0), ny - 1)
        c = cy * nx + cx
        k = start[i] if fill else 0
        for m in range(cstart[c], cstart[c + 1]):
            e = citems[m]
            # Boxes are expanded by the largest radius + skin; test this disc's own reach.
            if (
                x[i] + r[i] >= boxes[e, 0]
                and x[i] - r[i] <= boxes[e, 2]
                and y[i] + r[i] >= boxes[e, 1]
                and y[i] - r[i] <= boxes[e, 3]
            ):
                if fill:
                    elem[k] = e
                k += 1
        if not fill:
            counts[i] = k


class ElementCandidates(NamedTuple):
    start: I64
    elem: I32


def build_element_candidates(
    x: F64, y: F64, r: F64, corners: F64, grid: Grid, skin: float
) -> ElementCandidates:
    """Per disc, the elements (corners (ne,4,2), m) within ``skin`` of its surface's box."""
    n = x.size
    ne = corners.shape[0]
    if ne == 0:
        return ElementCandidates(np.zeros(n + 1, np.int64), np.zeros(0, np.int32))
    reach = float(r.max()) + skin
    boxes = np.empty((ne, 4))
    boxes[:, 0] = corners[:, :, 0].min(axis=1) - skin
    boxes[:, 1] = corners[:, :, 1].min(axis=1) - skin
    boxes[:, 2] = corners[:, :, 0].max(axis=1) + skin
    boxes[:, 3] = corners[:, :, 1].max(axis=1) + skin
    g = grid
    # Cells are registered with the box grown by the largest radius, so that a disc in a cell
    # next to the box (whose surface reaches in) still finds the element.
    grown = boxes + np.array([-reach + skin, -reach + skin, reach - skin, reach - skin])
    cstart, citems = _element_cells(grown, g.x0, g.y0, g.size, g.nx, g.ny)
    counts = np.zeros(n, np.int64)
    dummy_s = np.zeros(1, np.int64)
    dummy_e = np.zeros(1, np.int32)
    _candidates_pass(
        x,
        y,
        r,
        boxes,
        cstart,
        citems,
        g.x0,
        g.y0,
        g.size,
        g.nx,
        g.ny,
        counts,
        dummy_s,
        dummy_e,
        False,
    )
    start = _prefix(counts)
    elem = np.empty(int(start[-1]), np.int32)
    _candidates_pass(
        x, y, r, boxes, cstart, citems, g.x0, g.y0, g.size, g.nx, g.ny, counts, start, elem, True
    )
    return ElementCandidates(start, elem)


@nb.njit(parallel=True, **_JIT)
def carry_pair_history(old_row_start, old_pair_j, old_hist, new_to_old, row_start, pair_j):
    """Shear-spring history of each new pair, looked up in the old half list through the
    permutation ``new_to_old`` (new disc index -> old index): O(pairs), no sorting. The scalar
    is copied as it is when the pair's row owner changed: the owner's tangent t and the
    relative slip along it both flip, so the scalar (and the force +fs t on the owner) does
    not (contacts.py)."""
    n = row_start.size - 1
    out = np.zeros(pair_j.size)
    for i in nb.prange(n):
        oi = new_to_old[i]
        for k in range(row_start[i], row_start[i + 1]):
            oj = new_to_old[pair_j[k]]
            a = min(oi, oj)
            b = max(oi, oj)
            for m in range(old_row_start[a], old_row_start[a + 1]):
                if old_pair_j[m] == b:
                    out[k] = old_hist[m]
                    break
    return out


@nb.njit(parallel=True, **_JIT)
def carry_element_history(old_start, old_elem, old_hist, new_to_old, start, elem):
    """History of each new disc-element candidate from the old candidate list (see
    :func:`carry_pair_history`)."""
    n = start.size - 1
    out = np.zeros(elem.size)
    for i in nb.prange(n):
        oi = new_to_old[i]
        for k in range(start[i], start[i + 1]):
            for m in range(old_start[oi], old_start[oi + 1]):
                if old_elem[m] == elem[k]:
                    out[k] = old_hist[m]
                    break
    return out
