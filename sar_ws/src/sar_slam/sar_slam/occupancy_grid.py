"""Unbounded, tiled log-odds occupancy grid with copy-on-write tiles shared between particles.

Each particle of the Rao-Blackwellized filter carries its own map (eqs. 3.4-3.6, 3.14). After
resampling, several particles descend from one parent and their maps are identical except
where each integrates its next scans. The grid therefore stores the map as square tiles
(``tile_size`` x ``tile_size`` float32 log-odds) in a dict; ``copy()`` shares every tile, and a
tile is copied only when a particle writes to a tile it does not own (copy on write). Memory
then grows with the area the particles disagree about, not with particles x area.

The map has no fixed size: tiles are created when a scan touches them, so the grid grows in
whatever direction the robot drives -- it never needs to know the area's size.

Cell convention (sar_common.grid): global cell (row, col) = (floor(y / r), floor(x / r)) in the
map frame; exported arrays are [row, col] with row 0 at the bottom (the OccupancyGrid order).
Log-odds exactly 0.0 means "never observed" (the prior of eq. 3.14).
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable

import numpy as np

from sar_common.grid import GridMeta, logodds_to_occupancy

_CONTENT_IDS = itertools.count(1)


class TiledLogOddsGrid:
    """A log-odds grid made of shared, copy-on-write tiles.

    Args:
        resolution: cell size (m).
        tile_size: cells per tile side.
    """

    def __init__(self, resolution: float, tile_size: int = 64) -> None:
        if not (np.isfinite(resolution) and resolution > 0):
            raise ValueError(f"resolution must be > 0, got {resolution}")
        if tile_size < 4:
            raise ValueError(f"tile_size must be >= 4, got {tile_size}")
        self.resolution = float(resolution)
        self.tile_size = int(tile_size)
        self._tiles: dict[tuple[int, int], np.ndarray] = {}
        self._owned: set[tuple[int, int]] = set()
        self.version = 0
        # Grids with equal content_id hold exactly the same tiles (copies not yet written).
        self.content_id = next(_CONTENT_IDS)

    # -- sharing -------------------------------------------------------------------------
    def copy(self) -> TiledLogOddsGrid:
        """A new grid sharing every tile with this one; both give up ownership (COW)."""
        g = TiledLogOddsGrid.__new__(TiledLogOddsGrid)
        g.resolution = self.resolution
        g.tile_size = self.tile_size
        g._tiles = dict(self._tiles)
        g._owned = set()
        g.version = self.version
        g.content_id = self.content_id
        self._owned = set()
        return g

    @property
    def n_tiles(self) -> int:
        return len(self._tiles)

    def tile_ids(self) -> Iterable[int]:
        """Identities of the tile buffers (for memory accounting across particles)."""
        return (id(t) for t in self._tiles.values())

    def window_key(self, tr0: int, tc0: int, ntr: int, ntc: int) -> tuple:
        """A key equal for two grids whose window holds the same content (one grid and its
        unwritten copies, e.g. siblings after resampling)."""
        return (self.content_id, tr0, tc0, ntr, ntc)

    # -- windows ---------------------------------------------------------------------------
    def tile_window(self, x: float, y: float, half_extent: float) -> tuple[int, int, int, int]:
        """Tile range (tr0, tc0, ntr, ntc) of a square window of +-half_extent m around (x, y);
        the count is fixed by half_extent so windows of nearby poses have equal shapes."""
        span = self.tile_size * self.resolution
        n = int(np.ceil(2.0 * half_extent / span)) + 1
        tc0 = int(np.floor((x - half_extent) / span))
        tr0 = int(np.floor((y - half_extent) / span))
        return tr0, tc0, n, n

    def read_window(self, tr0: int, tc0: int, ntr: int, ntc: int,
                    out: np.ndarray | None = None) -> np.ndarray:
        """Dense float32 copy of the tiles [tr0, tr0+ntr) x [tc0, tc0+ntc); missing tiles 0.

        Args:
            out: optional (ntr*T, ntc*T) float32 array to fill instead of allocating.
        """
        t = self.tile_size
        if out is None:
            out = np.empty((ntr * t, ntc * t), dtype=np.float32)
        tiles = self._tiles
        for i in range(ntr):
            for j in range(ntc):
                tile = tiles.get((tr0 + i, tc0 + j))
                block = out[i * t:(i + 1) * t, j * t:(j + 1) * t]
                if tile is None:
                    block.fill(0.0)
                else:
                    block[...] = tile
        return out

    def write_window(self, tr0: int, tc0: int, window: np.ndarray, touched: np.ndarray) -> None:
        """Store back the tiles of `window` in which any `touched` cell lies (copy on write).

        Args:
            tr0, tc0: tile index of the window's first tile.
            window: (ntr*T, ntc*T) float32 log-odds, as from read_window, after updating.
            touched: same-shape bool mask of updated cells.
        """
        t = self.tile_size
        ntr, ntc = window.shape[0] // t, window.shape[1] // t
        self.write_tiles(tr0, tc0, window, touched.reshape(ntr, t, ntc, t).any(axis=(1, 3)))

    def write_tiles(self, tr0: int, tc0: int, window: np.ndarray, changed: np.ndarray) -> None:
        """Store back the tiles of `window` flagged in `changed` (copy on write).

        Args:
            tr0, tc0: tile index of the window's first tile.
            window: (ntr*T, ntc*T) float32 log-odds, as from read_window, after updating.
            changed: (ntr, ntc) bool, the tiles to store.
        """
        t = self.tile_size
        for i, j in zip(*np.nonzero(changed), strict=True):
            key = (tr0 + int(i), tc0 + int(j))
            block = window[i * t:(i + 1) * t, j * t:(j + 1) * t]
            if key in self._owned:
                self._tiles[key][...] = block
            else:
                self._tiles[key] = block.copy()
                self._owned.add(key)
        self.version += 1
        self.content_id = next(_CONTENT_IDS)

    # -- export ----------------------------------------------------------------------------
    def bounds(self) -> tuple[int, int, int, int] | None:
        """(tr_min, tc_min, tr_max, tc_max) of existing tiles, or None when empty."""
        if not self._tiles:
            return None
        keys = np.array(list(self._tiles.keys()))
        return (int(keys[:, 0].min()), int(keys[:, 1].min()),
                int(keys[:, 0].max()), int(keys[:, 1].max()))

    def to_dense(self) -> tuple[np.ndarray, GridMeta]:
        """All tiles as one float32 log-odds array [row, col] and its GridMeta (frame "")."""
        b = self.bounds()
        if b is None:
            return np.zeros((0, 0), dtype=np.float32), GridMeta(self.resolution)
        tr0, tc0, tr1, tc1 = b
        dense = self.read_window(tr0, tc0, tr1 - tr0 + 1, tc1 - tc0 + 1)
        span = self.tile_size * self.resolution
        return dense, GridMeta(self.resolution, tc0 * span, tr0 * span)

    def to_occupancy(self, frame_id: str = "") -> tuple[np.ndarray, GridMeta]:
        """int8 occupancy (-1 never observed, 0..100) and GridMeta in `frame_id`."""
        dense, meta = self.to_dense()
        occ = logodds_to_occupancy(dense)
        return occ, GridMeta(meta.resolution, meta.origin_x, meta.origin_y, 0.0, frame_id)

    def logodds_at(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Log-odds at map-frame points (m); 0 where no tile exists."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        y = np.atleast_1d(np.asarray(y, dtype=float))
        col = np.floor(x / self.resolution).astype(np.int64)
        row = np.floor(y / self.resolution).astype(np.int64)
        t = self.tile_size
        out = np.zeros(x.shape, dtype=np.float32)
        for k in range(x.size):
            tile = self._tiles.get((int(row[k] // t), int(col[k] // t)))
            if tile is not None:
                out[k] = tile[row[k] % t, col[k] % t]
        return out

    @classmethod
    def from_occupancy(cls, occ: np.ndarray, meta: GridMeta, tile_size: int = 64,
                       logodds_occupied: float = 4.0,
                       logodds_free: float = -4.0) -> TiledLogOddsGrid:
        """A grid holding a known map (for localisation): occupied >= 65, free <= 25.

        The grid's lattice has a cell corner at the frame origin, so the map's origin is
        rounded to the nearest lattice corner (a shift below half a cell when origin / r is
        not whole, e.g. Nav2's warehouse at -15.1 m / 0.03 m).
        """
        if meta.origin_yaw != 0.0:
            raise ValueError("only axis-aligned maps (origin yaw 0) are supported")
        g = cls(meta.resolution, tile_size)
        col_off = int(round(meta.origin_x / meta.resolution))
        row_off = int(round(meta.origin_y / meta.resolution))
        lo = np.zeros(occ.shape, dtype=np.float32)
        lo[(occ >= 0) & (occ <= 25)] = logodds_free
        lo[occ >= 65] = logodds_occupied
        t = tile_size
        tr0, tc0 = row_off // t, col_off // t
        tr1 = (row_off + occ.shape[0] - 1) // t
        tc1 = (col_off + occ.shape[1] - 1) // t
        win = np.zeros(((tr1 - tr0 + 1) * t, (tc1 - tc0 + 1) * t), dtype=np.float32)
        r, c = row_off - tr0 * t, col_off - tc0 * t
        win[r:r + occ.shape[0], c:c + occ.shape[1]] = lo
        touched = np.zeros(win.shape, dtype=bool)
        touched[r:r + occ.shape[0], c:c + occ.shape[1]] = True
        g.write_window(tr0, tc0, win, touched)
        return g


def shared_memory_bytes(grids: Iterable[TiledLogOddsGrid],
                        pending: Iterable[tuple[int, int, np.ndarray] | None] | None = None
                        ) -> int:
    """Bytes of tile storage held by a set of grids, counting each shared tile once.

    Args:
        grids: the grids.
        pending: optionally, per grid, a write_tiles(tr0, tc0, ..., changed) still to come
            (or None): the count is then the one after those writes -- a tile the grid does
            not own is replaced by its own copy, owned tiles are written in place.
    """
    grids = list(grids)
    pend = [None] * len(grids) if pending is None else list(pending)
    seen: dict[int, int] = {}
    new = 0
    for g, p in zip(grids, pend, strict=True):
        replaced: set[tuple[int, int]] = set()
        if p is not None:
            tr0, tc0, changed = p
            for i, j in zip(*np.nonzero(changed), strict=True):
                key = (tr0 + int(i), tc0 + int(j))
                if key not in g._owned:
                    replaced.add(key)
            new += len(replaced) * g.tile_size * g.tile_size * 4
        for key, tile in g._tiles.items():
            if key not in replaced:
                seen[id(tile)] = tile.nbytes
    return int(sum(seen.values())) + new
