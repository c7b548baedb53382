"""Compiled loops behind :mod:`dilight_review.engine.mffd` and :mod:`dilight_review.engine.refit`.

The formulas and the conventions (lattice layout, clamping, basis, refinement, the
one-to-one check) are those the two modules' docstrings describe; here they run as plain
loops so that a whole fit, a whole evaluation or a whole refit is one call. Every array is
float64 (indices int64) and C-contiguous; a lattice is ``(my + 3, mx + 3, 2)`` with row
``j + 1``, column ``i + 1`` holding node ``(i, j)``. The loops add in a fixed order, so
results are deterministic.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def _locate(value, origin, spacing, cells):
    """Cell index in ``[0, cells)`` and local parameter in ``[0, 1]`` of one coordinate,
    clamped to the lattice; index −1 when the coordinate is NaN."""
    position = (value - origin) / spacing
    if position != position:
        return -1, 0.0
    position = min(max(position, 0.0), float(cells))
    index = min(math.floor(position), cells - 1)
    return index, position - index


@njit(cache=True)
def _basis(u):
    """Uniform cubic B-spline basis at ``u``: a 4-tuple."""
    v = 1.0 - u
    u2 = u * u
    u3 = u * u * u
    return (v * v * v / 6.0, (3.0 * u3 - 6.0 * u2 + 4.0) / 6.0,
            (-3.0 * u3 + 3.0 * u2 + 3.0 * u + 1.0) / 6.0, u3 / 6.0)


@njit(cache=True)
def _basis_derivative(u):
    """Derivative of :func:`_basis` with respect to ``u``: a 4-tuple."""
    v = 1.0 - u
    u2 = u * u
    return (-v * v / 2.0, (9.0 * u2 - 12.0 * u) / 6.0, (-9.0 * u2 + 6.0 * u + 3.0) / 6.0,
            u2 / 2.0)


@njit(cache=True)
def _max_or_nan(largest, value):
    """``max(largest, value)`` where a NaN on either side wins (as ``np.maximum``)."""
    if largest != largest or value != value:
        return math.nan
    return value if value > largest else largest


@njit(cache=True)
def _stencil_sum(a, b, lattice, j, i, axis):
    """``Σ_{l,k} (a_l b_k) φ[j+l, i+k, axis]`` over the 4 × 4 stencil at cell ``(i, j)``.

    The 16 terms (row-major, ``n = 4l + k``) are added as numpy adds 16 contiguous values:
    term ``n`` with term ``n + 8``, then a balanced tree (the additions stay independent).
    """
    r0 = a[0] * b[0] * lattice[j, i, axis] + a[2] * b[0] * lattice[j + 2, i, axis]
    r1 = a[0] * b[1] * lattice[j, i + 1, axis] + a[2] * b[1] * lattice[j + 2, i + 1, axis]
    r2 = a[0] * b[2] * lattice[j, i + 2, axis] + a[2] * b[2] * lattice[j + 2, i + 2, axis]
    r3 = a[0] * b[3] * lattice[j, i + 3, axis] + a[2] * b[3] * lattice[j + 2, i + 3, axis]
    r4 = a[1] * b[0] * lattice[j + 1, i, axis] + a[3] * b[0] * lattice[j + 3, i, axis]
    r5 = a[1] * b[1] * lattice[j + 1, i + 1, axis] + a[3] * b[1] * lattice[j + 3, i + 1, axis]
    r6 = a[1] * b[2] * lattice[j + 1, i + 2, axis] + a[3] * b[2] * lattice[j + 3, i + 2, axis]
    r7 = a[1] * b[3] * lattice[j + 1, i + 3, axis] + a[3] * b[3] * lattice[j + 3, i + 3, axis]
    return ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))


@njit(cache=True)
def _square_sum(a, b):
    """``Σ_{l,k} (a_l b_k)²``, added in the order of :func:`_stencil_sum`."""
    upper, lower = a[0] * b[0], a[2] * b[0]
    r0 = upper * upper + lower * lower
    upper, lower = a[0] * b[1], a[2] * b[1]
    r1 = upper * upper + lower * lower
    upper, lower = a[0] * b[2], a[2] * b[2]
    r2 = upper * upper + lower * lower
    upper, lower = a[0] * b[3], a[2] * b[3]
    r3 = upper * upper + lower * lower
    upper, lower = a[1] * b[0], a[3] * b[0]
    r4 = upper * upper + lower * lower
    upper, lower = a[1] * b[1], a[3] * b[1]
    r5 = upper * upper + lower * lower
    upper, lower = a[1] * b[2], a[3] * b[2]
    r6 = upper * upper + lower * lower
    upper, lower = a[1] * b[3], a[3] * b[3]
    r7 = upper * upper + lower * lower
    return ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))


@njit(cache=True)
def _displace_into(points, origin_x, origin_y, spacing, control, add_points, result):
    """``f(p)`` (or ``p + f(p)`` when ``add_points``) for points ``(N, 2)`` into ``result``."""
    mx = control.shape[1] - 3
    my = control.shape[0] - 3
    for p in range(points.shape[0]):
        i, s = _locate(points[p, 0], origin_x, spacing, mx)
        j, t = _locate(points[p, 1], origin_y, spacing, my)
        if i < 0 or j < 0:
            result[p, 0] = math.nan
            result[p, 1] = math.nan
            continue
        along_s = _basis(s)
        along_t = _basis(t)
        fx = _stencil_sum(along_t, along_s, control, j, i, 0)
        fy = _stencil_sum(along_t, along_s, control, j, i, 1)
        if add_points:
            result[p, 0] = points[p, 0] + fx
            result[p, 1] = points[p, 1] + fy
        else:
            result[p, 0] = fx
            result[p, 1] = fy


@njit(cache=True)
def displace(points, origin_x, origin_y, spacing, control, add_points):
    """``f(p)`` (or ``p + f(p)`` when ``add_points``) for points ``(N, 2)``: ``(N, 2)``."""
    result = np.empty((points.shape[0], 2))
    _displace_into(points, origin_x, origin_y, spacing, control, add_points, result)
    return result


@njit(cache=True)
def _determinant_at(x, y, origin_x, origin_y, spacing, control):
    """``det(I + ∇f)`` at one point."""
    mx = control.shape[1] - 3
    my = control.shape[0] - 3
    i, s = _locate(x, origin_x, spacing, mx)
    j, t = _locate(y, origin_y, spacing, my)
    if i < 0 or j < 0:
        return math.nan
    along_s = _basis(s)
    along_t = _basis(t)
    slope_s = _basis_derivative(s)
    slope_t = _basis_derivative(t)
    dfx_dx = _stencil_sum(along_t, slope_s, control, j, i, 0)
    dfy_dx = _stencil_sum(along_t, slope_s, control, j, i, 1)
    dfx_dy = _stencil_sum(slope_t, along_s, control, j, i, 0)
    dfy_dy = _stencil_sum(slope_t, along_s, control, j, i, 1)
    # outside the lattice the clamped coordinate does not move: that derivative is 0
    x1 = origin_x + mx * spacing
    y1 = origin_y + my * spacing
    inside_x = 1.0 / spacing if origin_x <= x <= x1 else 0.0
    inside_y = 1.0 / spacing if origin_y <= y <= y1 else 0.0
    dfx_dx *= inside_x
    dfy_dx *= inside_x
    dfx_dy *= inside_y
    dfy_dy *= inside_y
    return (1.0 + dfx_dx) * (1.0 + dfy_dy) - dfx_dy * dfy_dx


@njit(cache=True)
def jacobian_determinants(points, origin_x, origin_y, spacing, control):
    """``det(I + ∇f)`` at points ``(N, 2)``: ``(N,)``."""
    result = np.empty(points.shape[0])
    for p in range(points.shape[0]):
        result[p] = _determinant_at(points[p, 0], points[p, 1], origin_x, origin_y, spacing,
                                    control)
    return result


@njit(cache=True)
def refine(control):
    """B-spline refinement of a lattice ``(my+3, mx+3, D)`` to ``(2my+3, 2mx+3, D)``."""
    rows = control.shape[0]
    columns = control.shape[1]
    depth = control.shape[2]
    tall = np.empty((2 * (rows - 3) + 3, columns, depth))
    for coarse in range(rows - 2):
        for column in range(columns):
            for axis in range(depth):
                # fine index 2I (I = 0..m) sits on coarse node I (array index I + 1)
                tall[2 * coarse + 1, column, axis] = (
                    control[coarse, column, axis] + 6.0 * control[coarse + 1, column, axis]
                    + control[coarse + 2, column, axis]) / 8.0
    for coarse in range(rows - 1):
        for column in range(columns):
            for axis in range(depth):
                # fine index 2I + 1 (I = -1..m) lies between coarse nodes I and I + 1
                tall[2 * coarse, column, axis] = (
                    control[coarse, column, axis] + control[coarse + 1, column, axis]) / 2.0
    fine = np.empty((tall.shape[0], 2 * (columns - 3) + 3, depth))
    for row in range(tall.shape[0]):
        for coarse in range(columns - 2):
            for axis in range(depth):
                fine[row, 2 * coarse + 1, axis] = (
                    tall[row, coarse, axis] + 6.0 * tall[row, coarse + 1, axis]
                    + tall[row, coarse + 2, axis]) / 8.0
        for coarse in range(columns - 1):
            for axis in range(depth):
                fine[row, 2 * coarse, axis] = (
                    tall[row, coarse, axis] + tall[row, coarse + 1, axis]) / 2.0
    return fine


@njit(cache=True)
def _approximate(src, residual, origin_x, origin_y, spacing, mx, my, corner, bases):
    """One BA level: control points ``(my+3, mx+3, 2)`` approximating ``residual`` ``(N, 2)``.

    Fills ``corner`` ``(N, 2)`` (row ``j``, column ``i`` of each point's stencil) and
    ``bases`` ``(N, 2, 4)`` (``B_k(s)`` and ``B_l(t)`` of each point) for later use.
    """
    # per control point: Σ w², Σ w³ z_x / Σw², Σ w³ z_y / Σw² over the points touching it
    sums = np.zeros((my + 3, mx + 3, 3))
    for p in range(src.shape[0]):
        i, s = _locate(src[p, 0], origin_x, spacing, mx)
        j, t = _locate(src[p, 1], origin_y, spacing, my)
        corner[p, 0] = j
        corner[p, 1] = i
        along_s = _basis(s)
        along_t = _basis(t)
        for k in range(4):
            bases[p, 0, k] = along_s[k]
            bases[p, 1, k] = along_t[k]
        total = _square_sum(along_t, along_s)  # > 0: the weights are ≥ 0 and sum to 1
        share_x = residual[p, 0] / total
        share_y = residual[p, 1] / total
        for row in range(4):
            for column in range(4):
                weight = along_t[row] * along_s[column]
                w2 = weight * weight
                w3 = w2 * weight
                sums[j + row, i + column, 0] += w2
                sums[j + row, i + column, 1] += w3 * share_x
                sums[j + row, i + column, 2] += w3 * share_y
    step = np.zeros((my + 3, mx + 3, 2))
    for row in range(my + 3):
        for column in range(mx + 3):
            if sums[row, column, 0] > 0.0:
                step[row, column, 0] = sums[row, column, 1] / sums[row, column, 0]
                step[row, column, 1] = sums[row, column, 2] / sums[row, column, 0]
    return step


@njit(cache=True)
def _cells_touched(step):
    """Cells ``(my, mx)`` whose value depends on a non-zero control point of ``step``."""
    my = step.shape[0] - 3
    mx = step.shape[1] - 3
    touched = np.zeros((my, mx), dtype=np.bool_)
    for row in range(my + 3):
        for column in range(mx + 3):
            if step[row, column, 0] != 0.0 or step[row, column, 1] != 0.0:
                for cell_row in range(max(row - 3, 0), min(row, my - 1) + 1):
                    for cell_column in range(max(column - 3, 0), min(column, mx - 1) + 1):
                        touched[cell_row, cell_column] = True
    return touched


@njit(cache=True)
def _cell_proven_safe(control, spacing, row, column, min_jacobian):
    """Whether the derivative bound keeps ``det(I + ∇f)`` above ``min_jacobian`` in a cell.

    Bounds on ``∂f/∂x``: the largest control-point difference along x over the cell's 4 × 3
    window, over ``h``; on ``∂f/∂y`` likewise along y over its 3 × 4 window; then
    ``det ≥ (1 − g_xx)(1 − g_yy) − g_xy g_yx`` (see ``mffd``).
    """
    g_xx = 0.0
    g_yx = 0.0
    g_xy = 0.0
    g_yy = 0.0
    for r in range(row, row + 4):
        for c in range(column, column + 3):
            g_xx = _max_or_nan(g_xx, abs(control[r, c + 1, 0] - control[r, c, 0]))
            g_yx = _max_or_nan(g_yx, abs(control[r, c + 1, 1] - control[r, c, 1]))
    for r in range(row, row + 3):
        for c in range(column, column + 4):
            g_xy = _max_or_nan(g_xy, abs(control[r + 1, c, 0] - control[r, c, 0]))
            g_yy = _max_or_nan(g_yy, abs(control[r + 1, c, 1] - control[r, c, 1]))
    g_xx /= spacing
    g_yx /= spacing
    g_xy /= spacing
    g_yy /= spacing
    room_x = 1.0 - g_xx
    room_y = 1.0 - g_yy
    if room_x < 0.0:
        room_x = 0.0
    if room_y < 0.0:
        room_y = 0.0
    low = room_x * room_y - g_xy * g_yx
    return low > min_jacobian and g_xx < 1.0 and g_yy < 1.0


@njit(cache=True)
def _one_to_one_where_changed(control, touched, origin_x, origin_y, spacing, local,
                              min_jacobian):
    """Whether ``det(I + ∇f)`` exceeds ``min_jacobian`` on the check grid (local parameters
    ``local`` per cell and axis) of every touched cell the derivative bound cannot clear."""
    for row in range(touched.shape[0]):
        for column in range(touched.shape[1]):
            if not touched[row, column]:
                continue
            if _cell_proven_safe(control, spacing, row, column, min_jacobian):
                continue
            for v in local:
                y = origin_y + (row + v) * spacing
                for u in local:
                    x = origin_x + (column + u) * spacing
                    determinant = _determinant_at(x, y, origin_x, origin_y, spacing, control)
                    if not determinant > min_jacobian:
                        return False
    return True


@njit(cache=True)
def bounding_box(first, second, corners):
    """``(min_x, min_y, max_x, max_y)`` over the rows of three ``(N, 2)`` arrays (NaN if
    any coordinate is NaN, as ``np.min``); infinities when all three are empty."""
    low_x = math.inf
    low_y = math.inf
    high_x = -math.inf
    high_y = -math.inf
    for points in (first, second, corners):
        for p in range(points.shape[0]):
            x = points[p, 0]
            y = points[p, 1]
            low_x = -_max_or_nan(-low_x, -x)
            low_y = -_max_or_nan(-low_y, -y)
            high_x = _max_or_nan(high_x, x)
            high_y = _max_or_nan(high_y, y)
    return low_x, low_y, high_x, high_y


@njit(cache=True)
def _largest_norm(residual):
    """Largest row norm of ``residual`` ``(N, 2)`` (NaN if any is NaN, 0 if empty)."""
    largest = 0.0
    for p in range(residual.shape[0]):
        norm = math.sqrt(residual[p, 0] ** 2 + residual[p, 1] ** 2)
        largest = _max_or_nan(largest, norm)
    return largest


@njit(cache=True)
def fit_levels(src, values, origin_x, origin_y, side, cells_x, cells_y, max_levels,
               tolerance, min_spacing, local, min_jacobian, max_damping_steps):
    """The multilevel fit of ``mffd.fit_mffd`` after the domain is chosen.

    Args:
        src: points ``(N, 2)``, finite and on the lattice; values: the displacements
            ``(N, 2)`` to fit there.
        origin_x, origin_y, side: the level-0 lattice's corner and cell size.
        cells_x, cells_y: level-0 cells along x and y.
        local: the check grid's local parameters per cell and axis ``(K,)``.

    Returns:
        ``(control, spacing, levels, largest, damping)``: the merged lattice and its cell
        size, the levels kept, the largest residual norm, and per level tried the damping
        step accepted (−1: the level folded and was dropped; −2: not tried).
    """
    count = src.shape[0]
    control = np.zeros((cells_y + 3, cells_x + 3, 2))
    control_spacing = side
    residual = values.copy()
    damping = np.full(max(max_levels, 0), -2, dtype=np.int64)
    levels = 0
    largest = _largest_norm(residual)
    corner = np.empty((count, 2), dtype=np.int64)
    bases = np.empty((count, 2, 4))
    for level in range(max_levels):
        if largest <= tolerance:
            break
        spacing = side / 2.0**level
        if level > 0 and spacing < min_spacing:
            break
        mx = cells_x * 2**level
        my = cells_y * 2**level
        base = control if level == 0 else refine(control)
        step = _approximate(src, residual, origin_x, origin_y, spacing, mx, my, corner, bases)
        # earlier levels passed the check everywhere; only cells this level moves can fold
        touched = _cells_touched(step)
        candidate = np.empty_like(base)
        factor = 1.0
        accepted = False
        for attempt in range(max_damping_steps + 1):
            factor = 0.5**attempt
            for row in range(base.shape[0]):
                for column in range(base.shape[1]):
                    for axis in range(2):
                        candidate[row, column, axis] = (base[row, column, axis]
                                                        + step[row, column, axis] * factor)
            if _one_to_one_where_changed(candidate, touched, origin_x, origin_y, spacing,
                                         local, min_jacobian):
                accepted = True
                damping[level] = attempt
                break
        if not accepted:
            damping[level] = -1
            break
        control = candidate
        control_spacing = spacing
        levels = level + 1
        # refinement is exact: the new lattice adds just the (damped) step at the points
        for p in range(count):
            j = corner[p, 0]
            i = corner[p, 1]
            along_s = (bases[p, 0, 0], bases[p, 0, 1], bases[p, 0, 2], bases[p, 0, 3])
            along_t = (bases[p, 1, 0], bases[p, 1, 1], bases[p, 1, 2], bases[p, 1, 3])
            fx = _stencil_sum(along_t, along_s, step, j, i, 0)
            fy = _stencil_sum(along_t, along_s, step, j, i, 1)
            residual[p, 0] = residual[p, 0] - factor * fx
            residual[p, 1] = residual[p, 1] - factor * fy
        largest = _largest_norm(residual)
    return control, control_spacing, levels, largest, damping


@njit(cache=True)
def _map_piece(piece, fit_basis, solve, origin_x, origin_y, spacing, control, samples,
               mapped, fitted):
    """Refit one cubic ``piece`` ``(4, 2)`` under the warp into ``fitted`` ``(4, 2)``;
    returns the largest sample distance (``samples``, ``mapped``: ``(S, 2)`` work space)."""
    count = fit_basis.shape[0]
    for k in range(count):
        x = 0.0
        y = 0.0
        for c in range(4):
            x += fit_basis[k, c] * piece[c, 0]
            y += fit_basis[k, c] * piece[c, 1]
        samples[k, 0] = x
        samples[k, 1] = y
    _displace_into(samples, origin_x, origin_y, spacing, control, True, mapped)
    for axis in range(2):
        start = mapped[0, axis]
        end = mapped[count - 1, axis]
        fitted[0, axis] = start
        fitted[3, axis] = end
        for inner in range(2):
            total = 0.0
            for k in range(count):
                total += solve[inner, k] * (mapped[k, axis] - fit_basis[k, 0] * start
                                            - fit_basis[k, 3] * end)
            fitted[1 + inner, axis] = total
    error = 0.0
    for k in range(count):
        x = 0.0
        y = 0.0
        for c in range(4):
            x += fit_basis[k, c] * fitted[c, 0]
            y += fit_basis[k, c] * fitted[c, 1]
        x -= mapped[k, 0]
        y -= mapped[k, 1]
        error = _max_or_nan(error, math.sqrt(x * x + y * y))
    return error


@njit(cache=True)
def refit_through_warp(points, sizes, fit_basis, solve, limit, max_depth, origin_x, origin_y,
                       spacing, control):
    """``refit.transform_curves`` under a warp, curve by curve, piece by piece (depth first,
    left half before right, so pieces come out in order along each curve).

    Args:
        points: all curves' control points ``(P, 2)``, one after the other; curve ``c`` has
            ``sizes[c]`` ≥ 4 rows and ``(sizes[c] − 1) // 3`` cubic segments.
        fit_basis: Bernstein basis at the fit samples ``(S, 4)``; solve: ``(2, S)``
            least-squares solve for the inner control points.
        limit: largest sample distance a piece may keep; max_depth: most halvings.

    Returns:
        ``(result, offsets)``: refitted control points of all curves ``(Q, 2)``, curve ``c``
        in rows ``offsets[c]:offsets[c + 1]``.
    """
    curves = sizes.shape[0]
    capacity = 16
    for c in range(curves):
        capacity += sizes[c]
    result = np.empty((capacity, 2))
    offsets = np.empty(curves + 1, dtype=np.int64)
    used = 0
    stack = np.empty((max_depth + 2, 4, 2))
    stack_depth = np.empty(max_depth + 2, dtype=np.int64)
    samples = np.empty((fit_basis.shape[0], 2))
    mapped = np.empty((fit_basis.shape[0], 2))
    piece = np.empty((4, 2))
    fitted = np.empty((4, 2))
    first = 0
    for c in range(curves):
        offsets[c] = used
        for segment in range(first, first + sizes[c] - 3, 3):
            for row in range(4):
                stack[0, row, 0] = points[segment + row, 0]
                stack[0, row, 1] = points[segment + row, 1]
            stack_depth[0] = 0
            top = 1
            while top > 0:
                top -= 1
                for row in range(4):
                    piece[row, 0] = stack[top, row, 0]
                    piece[row, 1] = stack[top, row, 1]
                depth = stack_depth[top]
                error = _map_piece(piece, fit_basis, solve, origin_x, origin_y, spacing,
                                   control, samples, mapped, fitted)
                if error <= limit or depth >= max_depth or not math.isfinite(error):
                    if used + 4 > capacity:
                        capacity *= 2
                        grown = np.empty((capacity, 2))
                        for row in range(used):
                            grown[row, 0] = result[row, 0]
                            grown[row, 1] = result[row, 1]
                        result = grown
                    for row in range(0 if used == offsets[c] else 1, 4):
                        result[used, 0] = fitted[row, 0]
                        result[used, 1] = fitted[row, 1]
                        used += 1
                    continue
                # de Casteljau at u = 0.5; right half below left so that left is refitted first
                for axis in range(2):
                    p01 = (piece[0, axis] + piece[1, axis]) / 2.0
                    p12 = (piece[1, axis] + piece[2, axis]) / 2.0
                    p23 = (piece[2, axis] + piece[3, axis]) / 2.0
                    p012 = (p01 + p12) / 2.0
                    p123 = (p12 + p23) / 2.0
                    mid = (p012 + p123) / 2.0
                    stack[top, 0, axis] = mid
                    stack[top, 1, axis] = p123
                    stack[top, 2, axis] = p23
                    stack[top, 3, axis] = piece[3, axis]
                    stack[top + 1, 0, axis] = piece[0, axis]
                    stack[top + 1, 1, axis] = p01
                    stack[top + 1, 2, axis] = p012
                    stack[top + 1, 3, axis] = mid
                stack_depth[top] = depth + 1
                stack_depth[top + 1] = depth + 1
                top += 2
        first += sizes[c]
    offsets[curves] = used
    return result[:used], offsets
