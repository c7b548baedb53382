"""The MFFD warp M of section 4.2: multilevel B-spline approximation (Lee, Wolberg and Shin
1997, "Scattered data interpolation with multilevel B-splines").

Given point pairs ``source_c → target_c`` it builds ``W(p) = p + f(p)`` where each component
of ``f`` is a uniform cubic B-spline function on a lattice over the points' bounding box plus
a margin (one extra ring of control points per side)::

    f(p) = Σ_{k,l=0..3} B_k(s) B_l(t) φ[j+l, i+k]     (p in cell (i, j), local (s, t))

One level of B-spline approximation (BA): each data point ``c`` with value ``z_c`` and
weights ``w_kl = B_k(s)B_l(t)`` proposes ``φ = w_kl z_c / Σw²`` to the 16 control points
around it; each control point takes ``Σ w² φ / Σ w²`` over the points that touch it, 0 where
none do. Multilevel: level 0 is one cell across the longer side, each next level halves the
spacing and fits what the levels before left (the residual). The levels are merged as they
go by B-spline refinement (per axis, a coarse lattice feeds the fine one with weights
1/8, 6/8, 1/8 and 1/2, 1/2), so the warp is a single lattice and costs 16 look-ups per
point whatever the number of levels.

Levels stop when the largest residual is under ``tolerance``, when the next lattice would be
finer than ``min_spacing`` (the spacing of the guideline samples: a finer lattice has cells
with no data and only fits noise), or after :data:`MAX_LEVELS`.

One-to-one: after each level the Jacobian determinant of ``W`` is checked on a grid of
:data:`CHECK_POINTS_PER_CELL` intervals per cell and axis, over the cells that level
changes and a bound on the derivatives (from control-point differences) cannot clear
(the others keep the determinant the earlier levels passed); when it is not above
:data:`MIN_JACOBIAN` somewhere, the level's own control points are damped (halved, up to
:data:`MAX_DAMPING_STEPS` times). A level that folds even then is dropped and the
refinement stops there. The check is on a grid, so a fold narrower than its spacing could
slip through; the derivative bound, where it clears a cell, holds everywhere in it.
Outside the lattice the warp is continued by its value on the lattice's boundary
(coordinates are clamped): continuous, and far from the drawing (the lattice covers the
drawings plus :data:`MARGIN_FRACTION` of their size on each side).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]

#: Finest level allowed: 2**7 = 128 cells across the longer side of the domain.
MAX_LEVELS = 8

#: Margin added around the data on each side, as a fraction of the data's larger extent:
#: the drawing around the guidelines must lie inside the lattice, not on its clamped rim.
MARGIN_FRACTION = 0.25

#: Default ``tolerance``: the fit stops when every residual is under this fraction of the
#: domain's larger extent (1e-4 of a 1000-unit drawing is a tenth of a unit).
RELATIVE_TOLERANCE = 1e-4

#: A warp whose Jacobian determinant falls to this or below somewhere is taken as folding
#: (0 is a fold; a margin keeps strokes from being squashed flat on the way there).
MIN_JACOBIAN = 0.05

#: Grid density of the one-to-one check, per lattice cell and axis.
CHECK_POINTS_PER_CELL = 3

#: How many times a folding level is halved before it is dropped.
MAX_DAMPING_STEPS = 6


def _basis(u: FloatArray) -> FloatArray:
    """Uniform cubic B-spline basis at local parameters ``u`` ``(N,)``; returns ``(N, 4)``."""
    v = 1.0 - u
    u2, u3 = u * u, u * u * u
    return np.stack((v * v * v / 6.0, (3.0 * u3 - 6.0 * u2 + 4.0) / 6.0,
                     (-3.0 * u3 + 3.0 * u2 + 3.0 * u + 1.0) / 6.0, u3 / 6.0), axis=-1)


def _basis_derivative(u: FloatArray) -> FloatArray:
    """Derivatives of :func:`_basis` with respect to ``u``; returns ``(N, 4)``."""
    v = 1.0 - u
    u2 = u * u
    return np.stack((-v * v / 2.0, (9.0 * u2 - 12.0 * u) / 6.0,
                     (-9.0 * u2 + 6.0 * u + 3.0) / 6.0, u2 / 2.0), axis=-1)


def _locate(values: FloatArray, origin: float, spacing: float, cells: int,
            ) -> tuple[IntArray, FloatArray]:
    """Cell index ``(N,)`` in ``[0, cells)`` and local parameter ``(N,)`` in ``[0, 1]``,
    coordinates clamped to the lattice."""
    position = np.clip((values - origin) / spacing, 0.0, float(cells))
    index = np.minimum(np.floor(position).astype(np.intp), cells - 1)
    return index, position - index


def _refine_rows(phi: FloatArray) -> FloatArray:
    """B-spline refinement along the first axis: ``m + 3`` control points become ``2m + 3``."""
    cells = phi.shape[0] - 3
    fine = np.empty((2 * cells + 3, *phi.shape[1:]))
    # fine index 2I (I = 0..m) sits on coarse node I (array index I + 1)
    fine[1::2] = (phi[:-2] + 6.0 * phi[1:-1] + phi[2:]) / 8.0
    # fine index 2I + 1 (I = -1..m) lies between coarse nodes I and I + 1
    fine[0::2] = (phi[:-1] + phi[1:]) / 2.0
    return fine


def _refine_columns(phi: FloatArray) -> FloatArray:
    """:func:`_refine_rows` along the second axis."""
    cells = phi.shape[1] - 3
    fine = np.empty((phi.shape[0], 2 * cells + 3, *phi.shape[2:]))
    fine[:, 1::2] = (phi[:, :-2] + 6.0 * phi[:, 1:-1] + phi[:, 2:]) / 8.0
    fine[:, 0::2] = (phi[:, :-1] + phi[:, 1:]) / 2.0
    return fine


def refine(control: FloatArray) -> FloatArray:
    """The same spline on a lattice twice as fine: ``(my+3, mx+3, 2)`` → ``(2my+3, 2mx+3, 2)``."""
    return _refine_columns(_refine_rows(control))


_OFFSETS = np.arange(4)


class MFFDWarp:
    """A warp ``W(p) = p + f(p)`` given by one cubic B-spline lattice (picklable, no closure).

    Attributes:
        origin: ``(x0, y0)`` of the lattice's cell ``(0, 0)``, canvas units.
        spacing: the cell size, canvas units.
        control: displacement control points, shape ``(my + 3, mx + 3, 2)``: row ``j + 1``,
            column ``i + 1`` holds lattice node ``(i, j)``; the last axis is ``(dx, dy)``.
        levels: how many levels were fitted (damped ones included).
        residual: the largest distance ``|W(source_c) − target_c|`` left by the fit.
    """

    def __init__(self, origin: tuple[float, float], spacing: float, control: FloatArray,
                 levels: int = 0, residual: float = 0.0) -> None:
        self.origin = (float(origin[0]), float(origin[1]))
        self.spacing = float(spacing)
        self.control = np.ascontiguousarray(control, dtype=np.float64)
        self.levels = int(levels)
        self.residual = float(residual)
        self._flat_x = np.ascontiguousarray(self.control[..., 0]).ravel()
        self._flat_y = np.ascontiguousarray(self.control[..., 1]).ravel()
        width = self.control.shape[1]
        self._stencil = (_OFFSETS[:, None] * width + _OFFSETS[None, :]).ravel()

    def __reduce__(self) -> tuple[type[MFFDWarp], tuple[object, ...]]:
        return (MFFDWarp, (self.origin, self.spacing, self.control, self.levels, self.residual))

    @property
    def cells(self) -> tuple[int, int]:
        """``(mx, my)``: cells along x and y."""
        return self.control.shape[1] - 3, self.control.shape[0] - 3

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(min_x, min_y, max_x, max_y)`` of the lattice, canvas units."""
        mx, my = self.cells
        x0, y0 = self.origin
        return x0, y0, x0 + mx * self.spacing, y0 + my * self.spacing

    def _gather(self, points: FloatArray) -> tuple[IntArray, FloatArray, FloatArray]:
        """Flat control indices ``(N, 16)`` (row-major 4×4 stencil) and local ``s``, ``t``."""
        mx, my = self.cells
        i, s = _locate(points[:, 0], self.origin[0], self.spacing, mx)
        j, t = _locate(points[:, 1], self.origin[1], self.spacing, my)
        return (j * (mx + 3) + i)[:, None] + self._stencil[None, :], s, t

    def displacement(self, points: npt.ArrayLike) -> FloatArray:
        """``f(p)`` for points ``(N, 2)``; returns ``(N, 2)`` canvas units."""
        array = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        if array.shape[0] == 0:
            return np.zeros((0, 2))
        flat, s, t = self._gather(array)
        weights = (_basis(t)[:, :, None] * _basis(s)[:, None, :]).reshape(-1, 16)
        return np.stack(((weights * self._flat_x[flat]).sum(axis=1),
                         (weights * self._flat_y[flat]).sum(axis=1)), axis=-1)

    def __call__(self, points: npt.ArrayLike) -> FloatArray:
        """``W(p) = p + f(p)`` for points ``(N, 2)``; returns ``(N, 2)``."""
        array = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        return array + self.displacement(array)

    def jacobian_determinant(self, points: npt.ArrayLike) -> FloatArray:
        """``det(I + ∇f)`` at points ``(N, 2)``; returns ``(N,)`` (1 for the identity)."""
        array = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        flat, s, t = self._gather(array)
        x0, y0, x1, y1 = self.bounds
        # outside the lattice the clamped coordinate does not move: that derivative is 0
        inside_x = ((array[:, 0] >= x0) & (array[:, 0] <= x1)) / self.spacing
        inside_y = ((array[:, 1] >= y0) & (array[:, 1] <= y1)) / self.spacing
        along_x = (_basis(t)[:, :, None] * _basis_derivative(s)[:, None, :]).reshape(-1, 16)
        along_y = (_basis_derivative(t)[:, :, None] * _basis(s)[:, None, :]).reshape(-1, 16)
        values_x, values_y = self._flat_x[flat], self._flat_y[flat]
        dfx_dx = (along_x * values_x).sum(axis=1) * inside_x
        dfy_dx = (along_x * values_y).sum(axis=1) * inside_x
        dfx_dy = (along_y * values_x).sum(axis=1) * inside_y
        dfy_dy = (along_y * values_y).sum(axis=1) * inside_y
        return (1.0 + dfx_dx) * (1.0 + dfy_dy) - dfx_dy * dfy_dx

    def check_grid(self, per_cell: int = CHECK_POINTS_PER_CELL,
                   cells: npt.ArrayLike | None = None) -> FloatArray:
        """Grid points, ``per_cell + 1`` per cell and axis, edges included: ``(N, 2)``.

        Args:
            per_cell: grid intervals per cell and axis.
            cells: boolean ``(my, mx)``: only these cells (all when ``None``).
        """
        mx, my = self.cells
        chosen = np.ones((my, mx), dtype=bool) if cells is None else np.asarray(cells, bool)
        rows, columns = np.nonzero(chosen)
        local = np.linspace(0.0, 1.0, per_cell + 1)
        grid_u, grid_v = np.meshgrid(local, local)
        x = self.origin[0] + (columns[:, None] + grid_u.ravel()[None, :]) * self.spacing
        y = self.origin[1] + (rows[:, None] + grid_v.ravel()[None, :]) * self.spacing
        return np.stack((x.ravel(), y.ravel()), axis=-1)

    def is_one_to_one(self, per_cell: int = CHECK_POINTS_PER_CELL,
                      minimum: float = MIN_JACOBIAN, cells: npt.ArrayLike | None = None) -> bool:
        """Whether the Jacobian determinant exceeds ``minimum`` on the check grid.

        ``cells`` limits the check to some cells (boolean ``(my, mx)``); all by default.
        """
        grid = self.check_grid(per_cell, cells)
        return bool(grid.shape[0] == 0 or self.jacobian_determinant(grid).min() > minimum)

    def __repr__(self) -> str:
        mx, my = self.cells
        return (f"MFFDWarp(origin={self.origin}, spacing={self.spacing:.4g}, cells={mx}x{my}, "
                f"levels={self.levels}, residual={self.residual:.3g})")


def _cells_touched(step: FloatArray) -> npt.NDArray[np.bool_]:
    """Cells ``(my, mx)`` whose value depends on a non-zero control point of ``step``."""
    nonzero = np.any(step != 0.0, axis=2)
    my, mx = step.shape[0] - 3, step.shape[1] - 3
    rows = nonzero[:my] | nonzero[1:my + 1] | nonzero[2:my + 2] | nonzero[3:my + 3]
    return rows[:, :mx] | rows[:, 1:mx + 1] | rows[:, 2:mx + 2] | rows[:, 3:mx + 3]


def _window_max(values: FloatArray, rows: int, columns: int, height: int,
                width: int) -> FloatArray:
    """Max of ``values`` over each ``height × width`` window: ``(rows, columns, ...)``
    (separably: over the window's rows, then its columns; any trailing axes ride along)."""
    tall = values[:rows].copy()
    for row in range(1, height):
        np.maximum(tall, values[row:row + rows], out=tall)
    result = tall[:, :columns].copy()
    for column in range(1, width):
        np.maximum(result, tall[:, column:column + columns], out=result)
    return result


def _cells_proven_safe(control: FloatArray, spacing: float) -> npt.NDArray[np.bool_]:
    """Cells ``(my, mx)`` where the Jacobian determinant is provably above the minimum.

    In a cell, ``∂f/∂x = (1/h) Σ_l B_l(t) Σ_k Q_k(s) (φ[l, k+1] − φ[l, k])`` with quadratic
    B-splines ``Q`` (non-negative, summing to 1), so each derivative is bounded by the
    largest control-point difference of its 4 × 3 window over ``h``; with bounds ``g`` on the
    four entries, ``det(I + ∇f) ≥ (1 − g_xx)(1 − g_yy) − g_xy g_yx``.
    """
    my, mx = control.shape[0] - 3, control.shape[1] - 3
    along_x = np.abs(np.diff(control, axis=1)) / spacing  # (my+3, mx+2, 2)
    along_y = np.abs(np.diff(control, axis=0)) / spacing  # (my+2, mx+3, 2)
    bound_x = _window_max(along_x, my, mx, 4, 3)  # ∂f_x/∂x, ∂f_y/∂x
    bound_y = _window_max(along_y, my, mx, 3, 4)  # ∂f_x/∂y, ∂f_y/∂y
    g_xx, g_yx = bound_x[..., 0], bound_x[..., 1]
    g_xy, g_yy = bound_y[..., 0], bound_y[..., 1]
    low = np.clip(1.0 - g_xx, 0.0, None) * np.clip(1.0 - g_yy, 0.0, None) - g_xy * g_yx
    return (low > MIN_JACOBIAN) & (g_xx < 1.0) & (g_yy < 1.0)


def _level_weights(points: FloatArray, origin: tuple[float, float], spacing: float,
                   cells: tuple[int, int]) -> tuple[IntArray, FloatArray]:
    """Where points fall on one level's lattice: flat control indices ``(N, 16)`` and the
    tensor-product weights ``B_k(s)B_l(t)`` ``(N, 16)`` (row-major 4 × 4 stencil)."""
    mx, my = cells
    i, s = _locate(points[:, 0], origin[0], spacing, mx)
    j, t = _locate(points[:, 1], origin[1], spacing, my)
    stencil = (_OFFSETS[:, None] * (mx + 3) + _OFFSETS[None, :]).ravel()
    flat = (j * (mx + 3) + i)[:, None] + stencil[None, :]
    return flat, (_basis(t)[:, :, None] * _basis(s)[:, None, :]).reshape(-1, 16)


def _approximate(flat: IntArray, weights: FloatArray, values: FloatArray,
                 cells: tuple[int, int]) -> FloatArray:
    """One BA level: control points ``(my+3, mx+3, 2)`` approximating ``values`` ``(N, 2)``
    at points with lattice indices ``flat`` and weights ``weights`` (both ``(N, 16)``)."""
    mx, my = cells
    w2 = weights * weights
    total = w2.sum(axis=1)  # > 0: the 16 weights are non-negative and sum to 1
    size = (my + 3) * (mx + 3)
    indices = flat.ravel()
    denominator = np.bincount(indices, weights=w2.ravel(), minlength=size)
    control = np.zeros((size, 2))
    touched = denominator > 0.0
    w3 = w2 * weights
    for axis in range(2):
        numerator = np.bincount(indices, weights=(w3 * (values[:, axis] / total)[:, None]
                                                  ).ravel(), minlength=size)
        control[touched, axis] = numerator[touched] / denominator[touched]
    return control.reshape(my + 3, mx + 3, 2)


def _at_points(control: FloatArray, flat: IntArray, weights: FloatArray) -> FloatArray:
    """A lattice's values ``(N, 2)`` at points given by their indices and weights."""
    values = control.reshape(-1, 2)
    return np.stack(((weights * values[:, 0][flat]).sum(axis=1),
                     (weights * values[:, 1][flat]).sum(axis=1)), axis=-1)


def _median_spacing(points: FloatArray) -> float:
    """Median distance from each point to its nearest other point (0 for < 2 points)."""
    if points.shape[0] < 2:
        return 0.0
    distances, _ = cKDTree(points).query(points, k=2)
    return float(np.median(distances[:, 1]))


def fit_mffd(source: npt.ArrayLike, target: npt.ArrayLike, *,
             bounds: tuple[float, float, float, float] | None = None,
             min_spacing: float | None = None, max_levels: int = MAX_LEVELS,
             tolerance: float | None = None) -> MFFDWarp:
    """Fit the warp carrying ``source`` points onto ``target`` points.

    Args:
        source: points ``(N, 2)`` (key i's guideline samples after A), canvas units.
        target: points ``(N, 2)`` (the paired samples of key j's guidelines).
        bounds: ``(min_x, min_y, max_x, max_y)`` the lattice must cover besides the points
            (the drawings it will be applied to); a margin is added around the union.
        min_spacing: no lattice finer than this (canvas units); by default the median
            nearest-neighbour distance of ``source`` (the guideline sample spacing).
        max_levels: at most this many levels.
        tolerance: stop once every residual is under this (canvas units); by default
            :data:`RELATIVE_TOLERANCE` times the domain's larger extent.

    Returns:
        the warp; the identity (zero lattice) when there are no points.
    """
    src = np.asarray(source, dtype=np.float64).reshape(-1, 2)
    dst = np.asarray(target, dtype=np.float64).reshape(-1, 2)
    if src.shape != dst.shape:
        raise ValueError(f"source and target differ in shape: {src.shape} vs {dst.shape}")
    corners = [src, dst]
    if bounds is not None:
        corners.append(np.array([[bounds[0], bounds[1]], [bounds[2], bounds[3]]]))
    everything = np.concatenate(corners)
    if everything.shape[0] == 0:
        return MFFDWarp((0.0, 0.0), 1.0, np.zeros((4, 4, 2)))
    low, high = everything.min(axis=0), everything.max(axis=0)
    extent = float((high - low).max())
    if not extent > 0.0:
        extent = 1.0
    low = low - MARGIN_FRACTION * extent
    high = high + MARGIN_FRACTION * extent
    side = float((high - low).max())
    cells0 = (max(1, math.ceil((high[0] - low[0]) / side - 1e-9)),
              max(1, math.ceil((high[1] - low[1]) / side - 1e-9)))
    origin = (float(low[0]), float(low[1]))
    if tolerance is None:
        tolerance = RELATIVE_TOLERANCE * side
    if min_spacing is None:
        min_spacing = _median_spacing(src)
    values = dst - src
    control = np.zeros((cells0[1] + 3, cells0[0] + 3, 2))
    warp = MFFDWarp(origin, side, control)
    residual = values.copy()
    levels = 0
    largest = float(np.sqrt((residual**2).sum(axis=1)).max()) if len(src) else 0.0
    for level in range(max_levels):
        if largest <= tolerance:
            break
        spacing = side / 2**level
        if level > 0 and spacing < min_spacing:
            break
        cells = (cells0[0] * 2**level, cells0[1] * 2**level)
        base = control if level == 0 else refine(control)
        flat, weights = _level_weights(src, origin, spacing, cells)
        step = _approximate(flat, weights, residual, cells)
        # earlier levels passed the check everywhere; only cells this level moves can fold,
        # and of those only the ones the derivative bound cannot clear need the grid
        touched = _cells_touched(step)
        accepted = None
        for damping in range(MAX_DAMPING_STEPS + 1):
            factor = 0.5**damping
            candidate = MFFDWarp(origin, spacing, base + step * factor)
            doubtful = touched & ~_cells_proven_safe(candidate.control, spacing)
            if not doubtful.any() or candidate.is_one_to_one(cells=doubtful):
                accepted = candidate
                break
        if accepted is None:
            break
        control, warp = accepted.control, accepted
        levels = level + 1
        # refinement is exact: the new lattice adds just the (damped) step at the points
        residual = residual - factor * _at_points(step, flat, weights)
        largest = float(np.sqrt((residual**2).sum(axis=1)).max())
    return MFFDWarp(warp.origin, warp.spacing, warp.control, levels, largest)
