"""Compiled (numba) loops of the projection, the occlusion and the edge / silhouette terms.

One implementation per kernel; the numpy-facing wrappers live in :mod:`hand.model.kinematics`,
:mod:`hand.tracking.occlusion`, :mod:`hand.tracking.edge` and :mod:`hand.tracking.silhouette`,
and the per-hypothesis Python references (:mod:`hand.testing`) share no code with these
loops, only the definitions. Every kernel loops over hypotheses in
the outer loop and keeps one hypothesis' geometry (a few kB) in registers and cache, so the
cost grows with the number of sample points and overlapping patch pairs, not with
temporaries. All kernels are compiled once per installation (``cache=True``), IEEE
semantics (``error_model="numpy"``: division by zero gives inf / NaN, no exception) and no
``fastmath`` (no reassociation, so the arithmetic is the one written here).
"""

from __future__ import annotations

import math

import numba
import numpy as np

_jit = numba.njit(cache=True, nogil=True, error_model="numpy")


# ----------------------------------------------------------------------------- projection
@_jit
def project_kernel(
    sin_t, cos_t, tx, ty, rot, scale, roll, pitch, parent, offset, rest, jstart, jcol, jk,
    jk2, length, half_base, half_tip,
):  # fmt: skip
    """Forward kinematics + orthographic projection of N poses (see ``ArticulatedModel``).

    ``sin_t, cos_t (N, J)`` of the joint angles; ``roll, pitch (N,)`` turn the whole hand
    out of the image plane first (radians: ``roll`` about the model's ``u`` axis, the
    finger direction, then ``pitch`` about the image's horizontal ``v`` axis; both zero
    leave every point where it was, bit for bit); per link ``l`` its joints are
    ``jstart[l]:jstart[l + 1]`` (columns ``jcol``, cross-product matrices ``jk`` and their
    squares ``jk2``). Returns ``quads (N, L, 4, 2)``, ``base, tip (N, L, 2)``, ``depth (N,
    L)``, ``facing (N, L)``.
    """
    n, n_links = sin_t.shape[0], parent.shape[0]
    quads = np.empty((n, n_links, 4, 2))
    base_img = np.empty((n, n_links, 2))
    tip_img = np.empty((n, n_links, 2))
    depth = np.empty((n, n_links))
    facing = np.empty((n, n_links))
    frames = np.empty((n_links, 3, 3))
    bases = np.empty((n_links, 3))
    r = np.empty((3, 3))
    rk = np.empty((3, 3))
    rk2 = np.empty((3, 3))
    pts = np.empty((6, 3))
    tilt = np.empty((3, 3))
    for p in range(n):
        cr, sr, k = math.cos(rot[p]), math.sin(rot[p]), scale[p]
        # tilt = R_v(pitch) @ R_u(roll): the hand's rigid turn out of the image plane
        ca, sa = math.cos(roll[p]), math.sin(roll[p])
        cb, sb = math.cos(pitch[p]), math.sin(pitch[p])
        tilt[0, 0], tilt[0, 1], tilt[0, 2] = cb, sb * sa, sb * ca
        tilt[1, 0], tilt[1, 1], tilt[1, 2] = 0.0, ca, -sa
        tilt[2, 0], tilt[2, 1], tilt[2, 2] = -sb, cb * sa, cb * ca
        for i in range(n_links):
            par = parent[i]
            if par < 0:
                for a in range(3):
                    bases[i, a] = offset[i, a]
                    for b in range(3):
                        r[a, b] = rest[i, a, b]
            else:
                for a in range(3):
                    bases[i, a] = bases[par, a] + (
                        frames[par, a, 0] * offset[i, 0]
                        + frames[par, a, 1] * offset[i, 1]
                        + frames[par, a, 2] * offset[i, 2]
                    )
                    for b in range(3):
                        r[a, b] = (
                            frames[par, a, 0] * rest[i, 0, b]
                            + frames[par, a, 1] * rest[i, 1, b]
                            + frames[par, a, 2] * rest[i, 2, b]
                        )
            for jt in range(jstart[i], jstart[i + 1]):
                # R @ (I + sin K + (1 - cos) K^2): Rodrigues
                sin_j, one_minus_cos = sin_t[p, jcol[jt]], 1.0 - cos_t[p, jcol[jt]]
                for a in range(3):
                    for b in range(3):
                        rk[a, b] = (
                            r[a, 0] * jk[jt, 0, b]
                            + r[a, 1] * jk[jt, 1, b]
                            + (r[a, 2] * jk[jt, 2, b])
                        )
                        rk2[a, b] = (
                            r[a, 0] * jk2[jt, 0, b]
                            + r[a, 1] * jk2[jt, 1, b]
                            + (r[a, 2] * jk2[jt, 2, b])
                        )
                for a in range(3):
                    for b in range(3):
                        r[a, b] = r[a, b] + sin_j * rk[a, b] + one_minus_cos * rk2[a, b]
            for a in range(3):
                frames[i, a, 0] = r[a, 0]
                frames[i, a, 1] = r[a, 1]
                frames[i, a, 2] = r[a, 2]
            half_b, half_t, link_length = half_base[i], half_tip[i], length[i]
            for a in range(3):
                base = bases[i, a]
                tip = base + link_length * r[a, 0]
                v = r[a, 1]
                pts[0, a] = base
                pts[1, a] = tip
                pts[2, a] = base + half_b * v
                pts[3, a] = base - half_b * v
                pts[4, a] = tip - half_t * v
                pts[5, a] = tip + half_t * v
            # tilted model (u, v, w) -> image:
            #   x = tx + k(-sin u - cos v), y = ty + k(-cos u + sin v)
            for c in range(6):
                u0, v0, w0 = pts[c, 0], pts[c, 1], pts[c, 2]
                pu = tilt[0, 0] * u0 + tilt[0, 1] * v0 + tilt[0, 2] * w0
                pv = tilt[1, 0] * u0 + tilt[1, 1] * v0 + tilt[1, 2] * w0
                pts[c, 2] = tilt[2, 0] * u0 + tilt[2, 1] * v0 + tilt[2, 2] * w0
                ix = tx[p] + k * (-sr * pu - cr * pv)
                iy = ty[p] + k * (-cr * pu + sr * pv)
                if c == 0:
                    base_img[p, i, 0], base_img[p, i, 1] = ix, iy
                elif c == 1:
                    tip_img[p, i, 0], tip_img[p, i, 1] = ix, iy
                else:
                    quads[p, i, c - 2, 0], quads[p, i, c - 2, 1] = ix, iy
            depth[p, i] = 0.5 * k * (pts[0, 2] + pts[1, 2])
            facing[p, i] = tilt[2, 0] * r[0, 2] + tilt[2, 1] * r[1, 2] + tilt[2, 2] * r[2, 2]
    return quads, base_img, tip_img, depth, facing


# ----------------------------------------------------------------------------- occlusion
# Helpers take scalars only: an array argument of a compiled call costs reference counting
# on every call, which in the inner loops here would cost more than the arithmetic.
@_jit
def _boxes(quads, p, box):
    """Bounding boxes ``box[l] = (x0, x1, y0, y1)`` of the patches of hypothesis ``p``."""
    for l in range(quads.shape[1]):
        x0, x1 = quads[p, l, 0, 0], quads[p, l, 0, 0]
        y0, y1 = quads[p, l, 0, 1], quads[p, l, 0, 1]
        for c in range(1, 4):
            x, y = quads[p, l, c, 0], quads[p, l, c, 1]
            x0, x1 = min(x0, x), max(x1, x)
            y0, y1 = min(y0, y), max(y1, y)
        box[l, 0], box[l, 1], box[l, 2], box[l, 3] = x0, x1, y0, y1


@_jit
def _occludes(depth, other_depth, l, l2):
    """Link ``l2`` (depth ``other_depth``) occludes ``l`` (depth ``depth``): nearer, or as
    near and later."""
    return other_depth > depth or (other_depth == depth and l2 > l)


@_jit
def _boxes_meet(ax0, ax1, ay0, ay1, bx0, bx1, by0, by1):
    return ax0 <= bx1 and bx0 <= ax1 and ay0 <= by1 and by0 <= ay1


@_jit
def occluding_pairs_kernel(quads, depth):
    """``meet (L, L, N)`` bool: link ``l2`` occludes ``l`` and their boxes meet."""
    n, n_links = quads.shape[0], quads.shape[1]
    meet = np.zeros((n_links, n_links, n), dtype=np.bool_)
    box = np.empty((n_links, 4))
    for p in range(n):
        _boxes(quads, p, box)
        for l in range(n_links):
            for l2 in range(n_links):
                if l2 != l and _occludes(depth[p, l], depth[p, l2], l, l2):
                    meet[l, l2, p] = _boxes_meet(
                        box[l, 0], box[l, 1], box[l, 2], box[l, 3],
                        box[l2, 0], box[l2, 1], box[l2, 2], box[l2, 3],
                    )  # fmt: skip
    return meet


@_jit
def _dot4(w0, w1, w2, w3, k0, k1, k2, k3):
    """The weighted sum ``w0 k0 + w1 k1 + w2 k2 + w3 k3``, in corner order."""
    return ((w0 * k0 + w1 * k1) + w2 * k2) + w3 * k3


@_jit
def occlusion_kernel(
    quads, depth, a_weights, b_weights, line_set, line_row, set_offset, set_lines, set_per,
    convex, sparse, sparse_corner, sparse_weight,
):  # fmt: skip
    """Occlusion of line-organised point sets (see ``ProjectedStates.occluded_points``).

    Lines ``j`` (all sets concatenated) have end weights ``a_weights[j], b_weights[j] (4,)``
    (``convex``: all of them non-negative, none all zero); line ``j`` is row ``line_row[j]``
    of set ``line_set[j]``, whose flat ``(N, L, n_lines, n_per)`` bool block starts at
    ``set_offset[s]`` of the returned buffer. ``sparse``: every end has at most two nonzero
    weights, ``sparse_weight[j, 0:2]`` at corners ``sparse_corner[j, 0:2]`` (the a end; 2:4
    the b end), the second 0 where there is one, so ``w0 k0 + w1 k1`` is the sum of the
    nonzero terms.
    """
    n, n_links = quads.shape[0], quads.shape[1]
    n_j = a_weights.shape[0]
    out = np.zeros(set_offset[-1], dtype=np.bool_)
    box = np.empty((n_links, 4))
    edge_coefs = np.empty((n_links, 3, 4))  # oriented edge functions of each patch
    at_corner = np.empty((4, 4))  # active edge functions of the occluder at the 4 corners
    for p in range(n):
        _boxes(quads, p, box)
        for l2 in range(n_links):
            # edge functions coef_x x + coef_y y + coef_1 of quad l2 (positive on all four:
            # inside)
            area2 = 0.0
            for c in range(4):
                cn = (c + 1) % 4
                area2 = area2 + (
                    quads[p, l2, c, 0] * quads[p, l2, cn, 1]
                    - quads[p, l2, cn, 0] * quads[p, l2, c, 1]
                )
            orientation = 1.0 if area2 > 0 else (-1.0 if area2 < 0 else 0.0)
            for e in range(4):
                en = (e + 1) % 4
                x, y = quads[p, l2, e, 0], quads[p, l2, e, 1]
                ex, ey = quads[p, l2, en, 0] - x, quads[p, l2, en, 1] - y
                edge_coefs[l2, 0, e] = -ey * orientation
                edge_coefs[l2, 1, e] = ex * orientation
                edge_coefs[l2, 2, e] = (ey * x - ex * y) * orientation
        for l in range(n_links):
            for l2 in range(n_links):
                if l2 == l or not _occludes(depth[p, l], depth[p, l2], l, l2):
                    continue
                if not _boxes_meet(
                    box[l, 0], box[l, 1], box[l, 2], box[l, 3],
                    box[l2, 0], box[l2, 1], box[l2, 2], box[l2, 3],
                ):  # fmt: skip
                    continue
                # edge functions of the occluding quad l2 at the occluded quad's corners; an
                # edge with every corner outside rejects the pair, and one with every corner
                # strictly inside bounds no segment between corners (convex weights: both
                # ends > 0, so -at_a / slope >= 1 or <= 0 even in rounded arithmetic)
                outside = False
                n_active = 0
                for e in range(4):
                    coef_x, coef_y = edge_coefs[l2, 0, e], edge_coefs[l2, 1, e]
                    coef_1 = edge_coefs[l2, 2, e]
                    largest = -np.inf
                    smallest = np.inf
                    for c in range(4):
                        v = coef_x * quads[p, l, c, 0] + coef_y * quads[p, l, c, 1] + coef_1
                        at_corner[n_active, c] = v
                        largest = max(largest, v)
                        smallest = min(smallest, v)
                    if largest <= 0:
                        outside = True
                        break
                    if not (convex and smallest > 0):
                        n_active += 1
                if outside:
                    continue
                for j in range(n_j):
                    # the open interval (lo, hi) of fractions strictly inside quad l2, kept as
                    # neg_lo = -lo (branch-free: selects, no early exits)
                    neg_lo, hi = 0.0, 1.0
                    for e in range(n_active):
                        k0, k1, k2, k3 = (
                            at_corner[e, 0],
                            at_corner[e, 1],
                            at_corner[e, 2],
                            at_corner[e, 3],
                        )
                        if sparse:  # at most two nonzero weights per end
                            at_a = (
                                sparse_weight[j, 0] * at_corner[e, sparse_corner[j, 0]]
                                + sparse_weight[j, 1] * at_corner[e, sparse_corner[j, 1]]
                            )
                            at_b = (
                                sparse_weight[j, 2] * at_corner[e, sparse_corner[j, 2]]
                                + sparse_weight[j, 3] * at_corner[e, sparse_corner[j, 3]]
                            )
                        else:
                            at_a = _dot4(
                                a_weights[j, 0], a_weights[j, 1], a_weights[j, 2],
                                a_weights[j, 3], k0, k1, k2, k3,
                            )  # fmt: skip
                            at_b = _dot4(
                                b_weights[j, 0], b_weights[j, 1], b_weights[j, 2],
                                b_weights[j, 3], k0, k1, k2, k3,
                            )  # fmt: skip
                        slope = at_b - at_a
                        ratio = at_a / slope
                        # slope == 0: no bound where the line is inside (at_a > 0), else empty
                        flat_bound = np.inf if at_a > 0 else -np.inf
                        hi = min(hi, -ratio if slope < 0 else np.inf)
                        neg_lo = min(
                            neg_lo, ratio if slope > 0 else (flat_bound if slope == 0 else np.inf)
                        )
                    if -neg_lo >= hi:
                        continue
                    s = line_set[j]
                    n_per = set_per[s]
                    n_points = float(n_per)
                    k_lo = min(max(np.floor(-neg_lo * n_points - 0.5) + 1.0, 0.0), n_points)
                    k_hi = min(max(np.ceil(hi * n_points - 0.5) - 1.0, -1.0), n_points - 1.0)
                    if k_hi < k_lo:
                        continue
                    row = set_offset[s] + ((p * n_links + l) * set_lines[s] + line_row[j]) * n_per
                    for k in range(int(k_lo), int(k_hi) + 1):
                        out[row + k] = True
    return out


# ----------------------------------------------------------------------------- edge term
@_jit
def _lateral_orient(vx, vy, step, n_orient, min_length):
    """Orientation index of the normal of a lateral ``(vx, vy)`` and whether it is long
    enough."""
    o = int(np.floor(math.atan2(vx, -vy) / step + 0.5)) % n_orient
    return o, math.hypot(vx, vy) >= min_length


@_jit
def edge_points_kernel(quads, lat_a, lat_b, fractions, step, n_orient, min_length):
    """Sample points ``x, y (N, L, 2, K)``, orientation ``(N, L, 2)``, long enough ``(N, L, 2)``.

    Point ``k`` of the lateral ``a -> b`` is ``(1 - f_k) a + f_k b``.
    """
    n, n_links, n_samples = quads.shape[0], quads.shape[1], fractions.shape[0]
    x = np.empty((n, n_links, 2, n_samples))
    y = np.empty((n, n_links, 2, n_samples))
    orient = np.empty((n, n_links, 2), dtype=np.int64)
    long_enough = np.empty((n, n_links, 2), dtype=np.bool_)
    for p in range(n):
        for l in range(n_links):
            for s in range(2):
                ax, ay = quads[p, l, lat_a[s], 0], quads[p, l, lat_a[s], 1]
                bx, by = quads[p, l, lat_b[s], 0], quads[p, l, lat_b[s], 1]
                orient[p, l, s], long_enough[p, l, s] = _lateral_orient(
                    bx - ax, by - ay, step, n_orient, min_length
                )
                for k in range(n_samples):
                    f = fractions[k]
                    x[p, l, s, k] = (1.0 - f) * ax + f * bx
                    y[p, l, s, k] = (1.0 - f) * ay + f * by
    return x, y, orient, long_enough


@_jit
def _pixel(x, y, h, w):
    """Pixel ``(floor(x + 0.5), floor(y + 0.5))`` and whether it lies in the image."""
    fx, fy = np.floor(x + 0.5), np.floor(y + 0.5)
    if fx >= 0.0 and fx < w and fy >= 0.0 and fy < h:
        return int(fx), int(fy), True
    return 0, 0, False


@_jit
def _line_sum(flat, base, tap_off, tap_weight, n_taps, o):
    """Gaussian-weighted count of the edge pixels on the search line of orientation ``o``
    through flat padded index ``base``, in tap order."""
    response = 0.0
    for t in range(n_taps):
        response += tap_weight[o, t] * flat[base + tap_off[o, t]]
    return response


@_jit
def edge_kernel(
    quads, occluded, links, lat_a, lat_b, fractions, step, n_orient, min_length, gain,
    log_table, stamp, generation, edges_padded, pad, tap_off, tap_weight, tap_n,
    cell, claim, claim_base,
):  # fmt: skip
    """Per-link sums of ``log(1 + gain * response)`` and numbers of the visible points.

    ``occluded (N, L, 2, K)``; ``links`` the sampled links; the points are those of
    :func:`edge_points_kernel`. The response of a pixel is summed along its search line in
    ``edges_padded`` (the edge map, uint8, zero-padded by ``pad``; taps ``tap_off
    (n_orient, T)`` flat offsets and ``tap_weight`` weights, ``tap_n[o]`` of them) in tap
    order, and ``log(1 + gain * response)`` is memoised in ``log_table (n_orient, H, W)``,
    entry ``i`` valid where ``stamp[i] == generation`` (``stamp`` uint16, same shape):
    hypotheses of one frame share most pixels.
    With ``cell > 0`` (the exclusion principle) a point whose orientation and
    ``cell``-pixel square were already claimed by an earlier point of the same hypothesis
    (links in ``links`` order, then laterals, then samples) counts as not visible:
    ``claim (n_orient, ceil(H / cell), ceil(W / cell))`` int64 holds ``claim_base + p + 1``
    where hypothesis ``p`` claimed it (entries below ``claim_base + 1`` are free).
    Returns ``sums (N, L_sel)``, ``counts (N, L_sel)`` int64.
    """
    n, n_samples = quads.shape[0], fractions.shape[0]
    h, w = log_table.shape[1], log_table.shape[2]
    n_sel = links.shape[0]
    padded_width = edges_padded.shape[1]
    flat = edges_padded.ravel()
    log_flat = log_table.ravel()
    stamp_flat = stamp.ravel()
    sums = np.zeros((n, n_sel))
    counts = np.zeros((n, n_sel), dtype=np.int64)
    for p in range(n):
        for li in range(n_sel):
            l = links[li]
            total = 0.0
            n_visible = 0
            for s in range(2):
                ax, ay = quads[p, l, lat_a[s], 0], quads[p, l, lat_a[s], 1]
                bx, by = quads[p, l, lat_b[s], 0], quads[p, l, lat_b[s], 1]
                o, long_enough = _lateral_orient(bx - ax, by - ay, step, n_orient, min_length)
                if not long_enough:
                    continue
                for k in range(n_samples):
                    if occluded[p, l, s, k]:
                        continue
                    f = fractions[k]
                    px, py, inside = _pixel((1.0 - f) * ax + f * bx, (1.0 - f) * ay + f * by, h, w)
                    if not inside:
                        continue
                    if cell > 0:
                        cy, cx = py // cell, px // cell
                        if claim[o, cy, cx] == claim_base + p + 1:
                            continue
                        claim[o, cy, cx] = claim_base + p + 1
                    idx = (o * h + py) * w + px
                    if stamp_flat[idx] == generation:
                        value = log_flat[idx]
                    else:
                        base = (py + pad) * padded_width + (px + pad)
                        response = _line_sum(flat, base, tap_off, tap_weight, tap_n[o], o)
                        value = math.log1p(gain * response)
                        log_flat[idx] = value
                        stamp_flat[idx] = generation
                    total += value
                    n_visible += 1
            sums[p, li] = total
            counts[p, li] = n_visible
    return sums, counts


@_jit
def response_table_kernel(ey, ex, h, w, tap_dx, tap_dy, tap_weight, tap_n):
    """``(n_orient, H, W)``: every edge pixel ``(ey[i], ex[i])`` scattered along each
    orientation's taps (edge pixels in the given order, taps in order)."""
    n_orient = tap_n.shape[0]
    out = np.zeros((n_orient, h, w))
    for o in range(n_orient):
        for i in range(ey.shape[0]):
            for t in range(tap_n[o]):
                ty, tx = ey[i] - tap_dy[o, t], ex[i] - tap_dx[o, t]
                if ty >= 0 and ty < h and tx >= 0 and tx < w:
                    out[o, ty, tx] += tap_weight[o, t]
    return out


@_jit
def response_direct_kernel(edges_padded, pad, tap_off, tap_weight, tap_n, o, py, px):
    """The response at query pixels ``(o, py, px)`` (1-D, in-image), summed along the lines."""
    padded_width = edges_padded.shape[1]
    flat = edges_padded.ravel()
    out = np.empty(o.shape[0])
    for i in range(o.shape[0]):
        base = (py[i] + pad) * padded_width + (px[i] + pad)
        out[i] = _line_sum(flat, base, tap_off, tap_weight, tap_n[o[i]], o[i])
    return out


# ----------------------------------------------------------------------------- silhouette
@_jit
def _corners(quads, p, l):
    """The four corners of patch ``l`` of hypothesis ``p``, as eight scalars."""
    q = quads[p, l]
    return q[0, 0], q[0, 1], q[1, 0], q[1, 1], q[2, 0], q[2, 1], q[3, 0], q[3, 1]


@_jit
def _corner_dets(x0, y0, x1, y1, x2, y2, x3, y3):
    """The area element ``det dP/d(u, v)`` at the corners (0,0), (0,1), (1,1), (1,0)."""
    du0x, du0y = x3 - x0, y3 - y0  # dP/du at v = 0 and v = 1
    du1x, du1y = x2 - x1, y2 - y1
    dv0x, dv0y = x1 - x0, y1 - y0  # dP/dv at u = 0 and u = 1
    dv1x, dv1y = x2 - x3, y2 - y3
    return (
        du0x * dv0y - du0y * dv0x,
        du1x * dv0y - du1y * dv0x,
        du1x * dv1y - du1y * dv1x,
        du0x * dv1y - du0y * dv1x,
    )


@_jit
def _bilinear(w0, w1, w2, w3, v0, v1, v2, v3):
    return ((w0 * v0 + w1 * v1) + w2 * v2) + w3 * v3


@_jit
def quadrature_kernel(quads, w_point):
    """Quadrature points ``x, y`` and area weights ``(N, L, G)`` (see ``quadrature``)."""
    n, n_links, n_g = quads.shape[0], quads.shape[1], w_point.shape[0]
    x = np.empty((n, n_links, n_g))
    y = np.empty((n, n_links, n_g))
    wt = np.empty((n, n_links, n_g))
    inv_g = 1.0 / n_g
    for p in range(n):
        for l in range(n_links):
            x0, y0, x1, y1, x2, y2, x3, y3 = _corners(quads, p, l)
            det0, det1, det2, det3 = _corner_dets(x0, y0, x1, y1, x2, y2, x3, y3)
            for g in range(n_g):
                w0, w1, w2, w3 = w_point[g, 0], w_point[g, 1], w_point[g, 2], w_point[g, 3]
                x[p, l, g] = _bilinear(w0, w1, w2, w3, x0, x1, x2, x3)
                y[p, l, g] = _bilinear(w0, w1, w2, w3, y0, y1, y2, y3)
                wt[p, l, g] = abs(_bilinear(w0, w1, w2, w3, det0, det1, det2, det3)) * inv_g
    return x, y, wt


@_jit
def silhouette_kernel(quads, occluded, w_point, img, h, w):
    """Per-link visible area and visible area inside the silhouette ``(N, L)`` each.

    The points and weights of :func:`quadrature_kernel`; ``occluded (N, L, G)`` (grid rows
    flattened); a point counts when inside the image and visible; ``img (H, W)`` is read at
    its pixel (``img`` empty: no overlap, zeros).
    """
    n, n_links, n_g = quads.shape[0], quads.shape[1], w_point.shape[0]
    read = img.shape[0] > 0
    area = np.zeros((n, n_links))
    overlap = np.zeros((n, n_links))
    inv_g = 1.0 / n_g
    for p in range(n):
        for l in range(n_links):
            x0, y0, x1, y1, x2, y2, x3, y3 = _corners(quads, p, l)
            det0, det1, det2, det3 = _corner_dets(x0, y0, x1, y1, x2, y2, x3, y3)
            area_sum = 0.0
            overlap_sum = 0.0
            for g in range(n_g):
                if occluded[p, l, g]:
                    continue
                w0, w1, w2, w3 = w_point[g, 0], w_point[g, 1], w_point[g, 2], w_point[g, 3]
                px, py, inside = _pixel(
                    _bilinear(w0, w1, w2, w3, x0, x1, x2, x3),
                    _bilinear(w0, w1, w2, w3, y0, y1, y2, y3), h, w,
                )  # fmt: skip
                if not inside:
                    continue
                wt = abs(_bilinear(w0, w1, w2, w3, det0, det1, det2, det3)) * inv_g
                area_sum += wt
                if read:
                    overlap_sum += wt * img[py, px]
            area[p, l] = area_sum
            overlap[p, l] = overlap_sum
    return area, overlap


# ------------------------------------------------------------------ rasterised union area
@_jit
def union_overlap_kernel(quads, prefix):
    """Area of each pose's union of convex quads and the sum of an image over it.

    ``quads (N, L, 4, 2)``; ``prefix (H, W + 1)`` the rows' prefix sums of the image
    (``prefix[r, c]`` = the sum of its first ``c`` pixels of row ``r``). A pixel belongs to
    a quad when its centre lies inside: the renderer's rule and arithmetic
    (:func:`hand.model.render._link_spans`, float32 row bounds, left edges inclusive, right
    exclusive), so the pixels are those :func:`hand.model.render.render_silhouettes` fills.
    Per pose the row spans of all links are sorted and merged, so a pixel under several
    quads counts once. Returns ``area, overlap (N,)``.
    """
    n, n_links = quads.shape[0], quads.shape[1]
    h, w = prefix.shape[0], prefix.shape[1] - 1
    area = np.zeros(n)
    overlap = np.zeros(n)
    span_row = np.empty(n_links * h, dtype=np.int64)
    span_lo = np.empty(n_links * h, dtype=np.int64)
    span_hi = np.empty(n_links * h, dtype=np.int64)
    row_start = np.zeros(h + 1, dtype=np.int64)
    slot_lo = np.empty(n_links * h, dtype=np.int64)
    slot_hi = np.empty(n_links * h, dtype=np.int64)
    lo_a = np.empty(4, dtype=np.float32)
    lo_b = np.empty(4, dtype=np.float32)
    hi_a = np.empty(4, dtype=np.float32)
    hi_b = np.empty(4, dtype=np.float32)
    alphas = np.empty(4)
    betas = np.empty(4)
    sides = np.zeros(4, dtype=np.int64)
    flat = prefix.ravel()
    for p in range(n):
        m = 0
        for l in range(n_links):
            twice = 0.0
            for k in range(4):
                k1 = (k + 1) % 4
                x0, y0 = quads[p, l, k, 0], quads[p, l, k, 1]
                twice += x0 * quads[p, l, k1, 1] - quads[p, l, k1, 0] * y0
            if twice == 0.0 or twice != twice:
                continue  # degenerate (zero-area) quad: covers nothing
            sgn = 1.0 if twice > 0.0 else -1.0
            top, bottom = -np.inf, np.inf
            y_min, y_max = np.inf, -np.inf
            n_lo, n_hi = 0, 0
            for k in range(4):
                sides[k] = 0
                k1 = (k + 1) % 4
                x, y = quads[p, l, k, 0], quads[p, l, k, 1]
                ex, ey = quads[p, l, k1, 0] - x, quads[p, l, k1, 1] - y
                y_min, y_max = min(y_min, y), max(y_max, y)
                a_, c1, c0 = -sgn * ey, sgn * ex, sgn * (ey * x - ex * y)
                if a_ > 0.0:
                    sides[k] = 1
                elif a_ < 0.0:
                    sides[k] = -1
                else:
                    y_edge = -c0 / c1
                    if c1 > 0.0:
                        top = max(top, np.ceil(y_edge))
                    elif c1 < 0.0:
                        bottom = min(bottom, np.floor(y_edge))
                alphas[k] = -c1 / a_ if a_ != 0.0 else 0.0
                betas[k] = -c0 / a_ if a_ != 0.0 else 0.0
            r0 = min(max(max(np.floor(y_min), top), 0.0), float(h))
            r1 = min(max(min(np.ceil(y_max), bottom), -1.0), float(h - 1))
            for k in range(4):
                if sides[k] == 1 and n_lo < 3:  # the renderer keeps three slots a side
                    lo_a[n_lo] = np.float32(alphas[k])
                    lo_b[n_lo] = np.float32(betas[k] + alphas[k] * r0)
                    n_lo += 1
                elif sides[k] == -1 and n_hi < 3:
                    hi_a[n_hi] = np.float32(alphas[k])
                    hi_b[n_hi] = np.float32(betas[k] + alphas[k] * r0)
                    n_hi += 1
            for i in range(int(r1 - r0 + 1.0)):
                kf = np.float32(i)
                lo = np.float32(-np.inf)
                for j in range(n_lo):
                    lo = max(lo, np.float32(lo_a[j] * kf) + lo_b[j])
                hi = np.float32(np.inf)
                for j in range(n_hi):
                    hi = min(hi, np.float32(hi_a[j] * kf) + hi_b[j])
                lo = min(max(np.ceil(lo), 0.0), float(w))
                hi = min(max(np.ceil(hi), 0.0), float(w))
                if hi > lo:
                    span_row[m], span_lo[m], span_hi[m] = int(r0) + i, int(lo), int(hi)
                    m += 1
        # bucket the spans by row (a counting sort), sort each row's few spans by their
        # start (insertion sort) and merge them
        row_start[:] = 0
        for t in range(m):
            row_start[span_row[t] + 1] += 1
        for r in range(h):
            row_start[r + 1] += row_start[r]
        for t in range(m):
            r = span_row[t]
            j = row_start[r]
            slot_lo[j], slot_hi[j] = span_lo[t], span_hi[t]
            row_start[r] += 1
        a_sum, o_sum = 0.0, 0.0
        begin = 0
        for r in range(h):
            end = row_start[r]  # after the placement pass: the end of row r's bucket
            for a_ in range(begin + 1, end):  # insertion sort by start
                lo_v, hi_v = slot_lo[a_], slot_hi[a_]
                b_ = a_ - 1
                while b_ >= begin and slot_lo[b_] > lo_v:
                    slot_lo[b_ + 1], slot_hi[b_ + 1] = slot_lo[b_], slot_hi[b_]
                    b_ -= 1
                slot_lo[b_ + 1], slot_hi[b_ + 1] = lo_v, hi_v
            reach = 0
            base = r * (w + 1)
            for a_ in range(begin, end):
                first = max(slot_lo[a_], reach)
                if slot_hi[a_] > first:
                    a_sum += slot_hi[a_] - first
                    o_sum += flat[base + slot_hi[a_]] - flat[base + first]
                    reach = slot_hi[a_]
            begin = end
        area[p] = a_sum
        overlap[p] = o_sum
    return area, overlap
