"""The tank's side walls as mirrors in the pressure gradient ([mps] tank_wall_gradient = "mirror").

A fluid row whose support reaches a side wall x = 0 or x = W (and not the floor) reads, in
place of the wall and dummy particles beyond that wall, the mirror images of its fluid
neighbours (and of itself) across the wall line, each with the pressure of the particle it
images (ghost fluid, Colagrossi & Landrino 2003, Comput. Phys. Commun. 152, 7-22):

    r_j' = (2 x_w - x_j, y_j),   p_j' = p_j.

For a vertical free-slip wall this is exact for hydrostatics (p does not vary along x) and for
the inviscid flow's pressure, which is even about the wall (u = 0 and d eta / dx = 0 there).
At the water line the image continues the free surface beyond the wall, so the corner row
sees a flat surface's support, not the wall column with the air switched in or out beside it
(``neumann.air_solids``): the small standing wave of ``scripts/standing_wave.py`` is carried
for 3 s at dt 0.5 and 0.25 ms (projection_candidates.md, thirty-third session).

Every image within re of row i is the image of i or of one of its neighbours (a reflection
only moves a particle away from rows on its own side), so the rows' lists and the halo
already hold them.  The PPE keeps the wall rows (``parmps.neumann``).
"""
from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def _slots(x, fluid, re, width):
    """The image's slot of every fluid particle within re of a side wall (-1 elsewhere, slots
    in particle order) and which wall it images across (0 left, 1 right)."""
    n = x.shape[0]
    slot = np.full(n, -1, np.int64)
    side = np.zeros(n, np.int64)
    m = 0
    for j in range(n):
        if not fluid[j]:
            continue
        dl = x[j, 0]
        dr = width - x[j, 0]
        if dl < re or dr < re:
            slot[j] = m
            side[j] = 0 if dl <= dr else 1
            m += 1
    return slot, side


@numba.njit(cache=True)
def _walk(x, fluid, solid, slot, side, indptr, indices, re, width, n_rows, n_tot, ptr, out,
          write):
    """One pass over the rows: their neighbours with the images in place of the solids,
    counted into ptr (``write`` False) or written into out at ptr (``write`` True)."""
    re2 = re * re
    for i in range(n_rows):
        pos = ptr[i] if write else 0
        mirrored = fluid[i] and x[i, 1] > re and slot[i] >= 0
        xw = 0.0 if side[i] == 0 else width
        if mirrored:            # the image of i itself
            dx = 2.0 * (xw - x[i, 0])
            if dx * dx < re2:
                if write:
                    out[pos] = n_tot + slot[i]
                pos += 1
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            if mirrored and solid[j]:
                continue
            if write:
                out[pos] = j
            pos += 1
            if mirrored and slot[j] >= 0 and side[j] == side[i]:
                dx = 2.0 * xw - x[j, 0] - x[i, 0]
                dy = x[j, 1] - x[i, 1]
                if dx * dx + dy * dy < re2:
                    if write:
                        out[pos] = n_tot + slot[j]
                    pos += 1
        if not write:
            ptr[i + 1] = pos


def mirrored_support(x: np.ndarray, p: np.ndarray, fluid: np.ndarray, solid: np.ndarray,
                     indptr: np.ndarray, indices: np.ndarray, re: float, width: float,
                     n_rows: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(x, p, indptr, indices) extended by the side walls' images (module docstring): the
    images follow the particles (rows and halo) in x and p, and the rows i < n_rows near a
    side wall list them in place of the tank's ``solid`` particles (walls and dummies)."""
    slot, side = _slots(x, fluid, re, width)
    src = np.flatnonzero(slot >= 0)
    img = x[src].copy()
    img[:, 0] = 2.0 * np.where(side[src] == 0, 0.0, width) - img[:, 0]     # 2 x_w - x_j
    ptr = np.zeros(n_rows + 1, np.int64)
    args = (x, fluid, solid, slot, side, indptr, indices, re, width, n_rows, len(x), ptr)
    _walk(*args, np.empty(0, indices.dtype), False)
    np.cumsum(ptr, out=ptr)
    idx = np.empty(ptr[n_rows], indices.dtype)
    _walk(*args, idx, True)
    return np.vstack([x, img]), np.r_[p, p[src]], ptr.astype(indptr.dtype), idx
