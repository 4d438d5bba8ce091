"""Cell-list construction of the Verlet pair list and of the wall-candidate lists,
and the transfer of shear history from an old list to a new one.

Lists are CSR: ``rowstart`` (n_rows + 1), sorted column indices per row. Pairs
have rows i and columns j > i; wall candidates have rows = walls and columns =
particles. Sorted rows let the history carry-over be a linear merge.
"""
import numpy as np

from ..jit import njit, pnjit, prange
from .layout import WAX, WAY, WBX, WBY


@njit
def _cell_grid(x, y, r, skin):
    n = x.size
    xmin, xmax, ymin, ymax, rmax = x[0], x[0], y[0], y[0], r[0]
    for i in range(n):
        xmin = min(xmin, x[i]); xmax = max(xmax, x[i])
        ymin = min(ymin, y[i]); ymax = max(ymax, y[i])
        rmax = max(rmax, r[i])
    cell = 2.0 * rmax + skin
    # a particle far away must not blow the grid up: coarsen to <= 4N + 16 cells
    while ((xmax - xmin) / cell + 1.0) * ((ymax - ymin) / cell + 1.0) > 4.0 * n + 16.0:
        cell *= 1.5
    ncx = int((xmax - xmin) / cell) + 1
    ncy = int((ymax - ymin) / cell) + 1
    cidx = np.empty(n, dtype=np.int64)
    counts = np.zeros(ncx * ncy + 1, dtype=np.int64)
    for i in range(n):
        cx = min(int((x[i] - xmin) / cell), ncx - 1)
        cy = min(int((y[i] - ymin) / cell), ncy - 1)
        c = cy * ncx + cx
        cidx[i] = c
        counts[c + 1] += 1
    for c in range(ncx * ncy):
        counts[c + 1] += counts[c]
    fill = counts[:-1].copy()
    items = np.empty(n, dtype=np.int64)
    for i in range(n):  # ascending i inside each cell
        c = cidx[i]
        items[fill[c]] = i
        fill[c] += 1
    return cidx, counts, items, ncx, ncy


@pnjit
def build_pairs(x, y, r, skin):
    """Verlet list of pairs (i < j) with centre distance < r_i + r_j + skin.

    Returns ``rowstart`` (N+1), ``pi``, ``pj`` (int64), rows sorted by j.
    """
    n = x.size
    rowstart = np.zeros(n + 1, dtype=np.int64)
    if n == 0:
        e = np.zeros(0, dtype=np.int64)
        return rowstart, e, e.copy()
    cidx, counts, items, ncx, ncy = _cell_grid(x, y, r, skin)
    cnt = np.zeros(n, dtype=np.int64)
    for i in prange(n):
        c = cidx[i]
        cx = c % ncx
        cy = c // ncx
        k = 0
        for ddy in range(-1, 2):
            yy = cy + ddy
            if yy < 0 or yy >= ncy:
                continue
            for ddx in range(-1, 2):
                xx = cx + ddx
                if xx < 0 or xx >= ncx:
                    continue
                cc = yy * ncx + xx
                for q in range(counts[cc], counts[cc + 1]):
                    j = items[q]
                    if j <= i:
                        continue
                    dx = x[j] - x[i]
                    dy = y[j] - y[i]
                    lim = r[i] + r[j] + skin
                    if dx * dx + dy * dy < lim * lim:
                        k += 1
        cnt[i] = k
    for i in range(n):
        rowstart[i + 1] = rowstart[i] + cnt[i]
    npair = rowstart[n]
    pi = np.empty(npair, dtype=np.int64)
    pj = np.empty(npair, dtype=np.int64)
    for i in prange(n):
        c = cidx[i]
        cx = c % ncx
        cy = c // ncx
        k = rowstart[i]
        for ddy in range(-1, 2):
            yy = cy + ddy
            if yy < 0 or yy >= ncy:
                continue
            for ddx in range(-1, 2):
                xx = cx + ddx
                if xx < 0 or xx >= ncx:
                    continue
                cc = yy * ncx + xx
                for q in range(counts[cc], counts[cc + 1]):
                    j = items[q]
                    if j <= i:
                        continue
                    dx = x[j] - x[i]
                    dy = y[j] - y[i]
                    lim = r[i] + r[j] + skin
                    if dx * dx + dy * dy < lim * lim:
                        pi[k] = i
                        pj[k] = j
                        k += 1
        # insertion sort of the (short) row
        a = rowstart[i]
        for p in range(a + 1, k):
            v = pj[p]
            q = p - 1
            while q >= a and pj[q] > v:
                pj[q + 1] = pj[q]
                q -= 1
            pj[q + 1] = v
    return rowstart, pi, pj


@njit
def segment_distance2(px, py, ax, ay, bx, by):
    """Squared distance from a point to segment AB and the closest point."""
    ex = bx - ax
    ey = by - ay
    L2 = ex * ex + ey * ey
    s = 0.0
    if L2 > 0.0:
        s = ((px - ax) * ex + (py - ay) * ey) / L2
        s = min(1.0, max(0.0, s))
    cx = ax + s * ex
    cy = ay + s * ey
    return (px - cx) ** 2 + (py - cy) ** 2, cx, cy


@njit
def build_wall_candidates(x, y, r, WF, skin):
    """CSR list (rows = walls) of particles closer than r + skin to each segment."""
    nw = WF.shape[1]
    n = x.size
    rowstart = np.zeros(nw + 1, dtype=np.int64)
    cnt = 0
    for w in range(nw):
        for i in range(n):
            d2, cx, cy = segment_distance2(x[i], y[i], WF[WAX, w], WF[WAY, w], WF[WBX, w],
                                           WF[WBY, w])
            lim = r[i] + skin
            if d2 < lim * lim:
                cnt += 1
        rowstart[w + 1] = cnt
    cp = np.empty(cnt, dtype=np.int64)
    cw = np.empty(cnt, dtype=np.int64)
    k = 0
    for w in range(nw):
        for i in range(n):
            d2, cx, cy = segment_distance2(x[i], y[i], WF[WAX, w], WF[WAY, w], WF[WBX, w],
                                           WF[WBY, w])
            lim = r[i] + skin
            if d2 < lim * lim:
                cp[k] = i
                cw[k] = w
                k += 1
    return rowstart, cw, cp


@pnjit
def carry_history(old_rowstart, old_col, old_val, new_rowstart, new_col):
    """Values of the old list copied to the same (row, col) entries of the new one
    (0 for new entries); both lists have sorted rows."""
    nrow = new_rowstart.size - 1
    out = np.zeros(new_col.size)
    nold = old_rowstart.size - 1
    for i in prange(nrow):
        if i >= nold:
            continue
        p = old_rowstart[i]
        pe = old_rowstart[i + 1]
        for q in range(new_rowstart[i], new_rowstart[i + 1]):
            c = new_col[q]
            while p < pe and old_col[p] < c:
                p += 1
            if p < pe and old_col[p] == c:
                out[q] = old_val[p]
    return out
