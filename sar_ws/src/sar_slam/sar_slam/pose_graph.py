"""Sparse 2-D pose-graph optimisation (Gauss-Newton on the normal equations, scipy.sparse).

Nodes are poses (x, y, theta). An edge (i, j, z, L) says "node j seen from node i is z" with
square-root information L (3 x 3, residual r = L (x_i^-1 x_j (-) z), cost |r|^2); j = -1 makes
it a unary edge "node i is z" in the map frame (a scan-to-map match). Robust IRLS weights
(Cauchy) keep a wrong loop closure from bending the whole graph.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sar_common.motion import wrap_angle


@dataclass
class Edges:
    """A batch of edges of one kind (so that each kind can be rescaled on its own)."""

    i: np.ndarray        # (E,) int
    j: np.ndarray        # (E,) int, -1 = unary (map frame)
    z: np.ndarray        # (E, 3)
    sqrt_info: np.ndarray  # (E, 3, 3)
    robust: float = 0.0  # Cauchy scale on |r| (0 = plain least squares)


def _residuals(x: np.ndarray, e: Edges) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(raw error (E, 3), d err / d x_i (E, 3, 3), d err / d x_j (E, 3, 3))."""
    xi = x[e.i]
    unary = e.j < 0
    xj = x[np.where(unary, 0, e.j)]
    c, s = np.cos(xi[:, 2]), np.sin(xi[:, 2])
    dx, dy = xj[:, 0] - xi[:, 0], xj[:, 1] - xi[:, 1]
    err = np.empty((e.i.size, 3))
    err[:, 0] = c * dx + s * dy - e.z[:, 0]
    err[:, 1] = -s * dx + c * dy - e.z[:, 1]
    err[:, 2] = wrap_angle(xj[:, 2] - xi[:, 2] - e.z[:, 2])
    ji = np.zeros((e.i.size, 3, 3))
    jj = np.zeros((e.i.size, 3, 3))
    ji[:, 0, 0], ji[:, 0, 1], ji[:, 0, 2] = -c, -s, -s * dx + c * dy
    ji[:, 1, 0], ji[:, 1, 1], ji[:, 1, 2] = s, -c, -c * dx - s * dy
    ji[:, 2, 2] = -1.0
    jj[:, 0, 0], jj[:, 0, 1] = c, s
    jj[:, 1, 0], jj[:, 1, 1] = -s, c
    jj[:, 2, 2] = 1.0
    if unary.any():  # node i itself against z in the map frame
        u = unary
        err[u, 0] = xi[u, 0] - e.z[u, 0]
        err[u, 1] = xi[u, 1] - e.z[u, 1]
        err[u, 2] = wrap_angle(xi[u, 2] - e.z[u, 2])
        ji[u] = np.eye(3)
        jj[u] = 0.0
    return err, ji, jj


def whitened(x: np.ndarray, e: Edges) -> np.ndarray:
    """(E, 3) residuals L @ err."""
    err, _, _ = _residuals(x, e)
    return np.einsum("eab,eb->ea", e.sqrt_info, err)


def optimise(x0: np.ndarray, groups: list[Edges], iterations: int = 10,
             fixed: int | None = None, tol: float = 1e-6) -> np.ndarray:
    """Gauss-Newton with robust IRLS weights; returns the optimised (N, 3) poses.

    Args:
        x0: (N, 3) initial poses.
        groups: edge batches.
        iterations: Gauss-Newton steps at most.
        fixed: a node held fixed (gauge) when no unary edge anchors the graph.
        tol: stop when the largest step is below this (m / rad).
    """
    # scipy only here: importing it costs ~1 s of CPU that `./sar slam` without a graph saves
    import scipy.sparse as sp
    from scipy.sparse.linalg import spsolve

    x = np.asarray(x0, dtype=np.float64).copy()
    n = x.shape[0]
    for _ in range(iterations):
        rows, cols, vals = [], [], []
        g = np.zeros(3 * n)
        for e in groups:
            if e.i.size == 0:
                continue
            err, ji, jj = _residuals(x, e)
            r = np.einsum("eab,eb->ea", e.sqrt_info, err)
            w = np.ones(e.i.size)
            if e.robust > 0:
                w = 1.0 / (1.0 + (r ** 2).sum(axis=1) / e.robust ** 2)
            ai = np.einsum("eab,ebc->eac", e.sqrt_info, ji)
            aj = np.einsum("eab,ebc->eac", e.sqrt_info, jj)
            binary = e.j >= 0
            blocks = [(e.i, e.i, ai, ai)]
            if binary.any():
                blocks += [(e.i[binary], e.j[binary], ai[binary], aj[binary]),
                           (e.j[binary], e.i[binary], aj[binary], ai[binary]),
                           (e.j[binary], e.j[binary], aj[binary], aj[binary])]
            for p, q, a, b in blocks:
                wk = w[:a.shape[0]] if a.shape[0] == e.i.size else w[binary]
                h = np.einsum("e,eka,ekb->eab", wk, a, b)
                rr = np.repeat(3 * p[:, None] + np.arange(3)[None], 3, axis=1)
                cc = np.tile(3 * q[:, None] + np.arange(3)[None], (1, 3))
                rows.append(rr.ravel())
                cols.append(cc.ravel())
                vals.append(h.reshape(-1, 9).ravel())
            np.add.at(g, (3 * e.i[:, None] + np.arange(3)).ravel(),
                      np.einsum("e,eka,ek->ea", w, ai, r).ravel())
            if binary.any():
                np.add.at(g, (3 * e.j[binary][:, None] + np.arange(3)).ravel(),
                          np.einsum("e,eka,ek->ea", w[binary], aj[binary], r[binary]).ravel())
        hm = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows),
                                                     np.concatenate(cols))), shape=(3 * n, 3 * n))
        damp = sp.identity(3 * n, format="csr") * 1e-9
        if fixed is not None:
            pin = np.zeros(3 * n)
            pin[3 * fixed:3 * fixed + 3] = 1e12
            damp = damp + sp.diags(pin)
        dx = spsolve((hm + damp).tocsc(), -g)
        x += dx.reshape(n, 3)
        x[:, 2] = wrap_angle(x[:, 2])
        if np.abs(dx).max() < tol:
            break
    return x
