"""Front-camera and bird's-eye-view renderers: compiled kernels over the cached town raster.

Nothing is redrawn from the town's polygons per frame:

* **Ground.** Every (sub)pixel ray's ground intersection is fixed in the camera frame (the ground
  is flat), so it is computed once (:func:`town_gym.views.camera.projection.ground_lookup`), moved by the
  ego pose and gathered from the raster with two taps along the major axis of the pixel's ground
  footprint, each from the mip level of half that axis (a two-tap anisotropic filter), so thin and
  distant markings fade instead of breaking up or shimmering, without blurring across the view.
* **Vertical structures** (facades, barriers, tunnel walls, poles; other vehicles as boxes) are
  ray cast exactly per (sub)pixel: the front-facing edges near the camera are found through a
  uniform grid, binned to the image columns whose rays can cross them and sorted by distance; a
  ray tests its column's edges front to back and stops at the first edge farther than its best hit
  (ground, wall, the top of a low structure or a ceiling). A hit at height ``z`` between 0 and the
  structure's height is a wall, so heights are in perspective and walls hide the ground behind.
* **Ceilings** (tunnel roofs, overpass decks) are hit by rays going up; the ground under them is
  darkened through the raster's shade bit.
* **Sky**: a gradient from the horizon colour to the zenith colour with the ray's elevation.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np

from town_gym.road.town import ccw
from town_gym.views.camera.config import CameraConfig
from town_gym.views.camera.projection import footprint_axes, pixel_rays
from town_gym.views.camera.raster import TownRaster
from town_gym.views.camera.style import Style
from town_gym.views.camera.weather import (
    FX_FOG,
    FX_NIGHT,
    FX_SHADOW,
    FX_TEXTURE,
    FX_WET,
    LIT_WINDOW_COLOR,
    WEATHERS,
    Weather,
    kernel_effects,
)

_GROUND, _SKY, _WALL, _TOP, _CEIL = 0, 1, 2, 3, 4
_GRID_CELL = 16.0  # m
VEHICLE_HEIGHT = 1.5  # m, box height of a vehicle given without one
CAR_MIN_LENGTH = 2.5  # m, boxes at least this long ...
CAR_MAX_HEIGHT = 2.5  # m, ... and at most this high are cars: they get side windows
BOX_COLUMNS = ("x", "y", "yaw", "length", "width", "height", "color")
"""Columns of the box array the renderers draw (other vehicles, pedestrians): position (m), heading
(rad), length along the heading, width and height (m), and a colour packed as ``0xRRGGBB`` (or -1:
the style's vehicle colour of the box's row). ``(N, 5)`` arrays get ``VEHICLE_HEIGHT`` and -1."""
DECK_THICKNESS = 1.2  # m, visible rim of a ceiling (tunnel portal lintel, overpass deck edge)


@numba.njit(cache=True, inline="always")
def _pip(px, py, verts, v0, nv):  # pragma: no cover - compiled
    inside = False
    j = v0 + nv - 1
    for i in range(v0, v0 + nv):
        xi, yi = verts[i, 0], verts[i, 1]
        xj, yj = verts[j, 0], verts[j, 1]
        if (yi > py) != (yj > py):
            if px < (xj - xi) * (py - yi) / (yj - yi) + xi:
                inside = not inside
        j = i
    return inside


def as_boxes(boxes: np.ndarray | None) -> np.ndarray:
    """Boxes as the ``(N, 7)`` float64 array of :data:`BOX_COLUMNS` (from ``(N, 5)`` or ``(N, 7)``)."""
    if boxes is None or len(boxes) == 0:
        return np.zeros((0, 7), dtype=np.float64)
    b = np.asarray(boxes, dtype=np.float64)
    if b.ndim != 2 or b.shape[1] not in (5, 7):
        raise ValueError(f"boxes must be an (N, 5) or (N, 7) array of {BOX_COLUMNS}, got shape {b.shape}")
    if b.shape[1] == 5:
        extra = np.empty((len(b), 2))
        extra[:, 0] = VEHICLE_HEIGHT
        extra[:, 1] = -1.0
        b = np.concatenate([b, extra], axis=1)
    return np.ascontiguousarray(b)


@numba.njit(cache=True, inline="always")
def _push_edge(cand, cid, nc, x0, y0, x1, y1, eid, cam_x, cam_y, cy, sy):  # pragma: no cover - compiled
    """Append edge ``eid`` (world ends) in camera coordinates if it faces the camera; grows the buffers."""
    # front-facing: camera on the outward (right-hand) side of the CCW edge
    if (x1 - x0) * (cam_y - y0) - (y1 - y0) * (cam_x - x0) >= 0.0:
        return cand, cid, nc
    if nc == cand.shape[0]:
        cand = np.concatenate((cand, np.empty_like(cand)))
        cid = np.concatenate((cid, np.empty_like(cid)))
    dx0, dy0, dx1, dy1 = x0 - cam_x, y0 - cam_y, x1 - cam_x, y1 - cam_y
    cand[nc, 0] = dx0 * cy + dy0 * sy
    cand[nc, 1] = -dx0 * sy + dy0 * cy
    cand[nc, 2] = dx1 * cy + dy1 * sy
    cand[nc, 3] = -dx1 * sy + dy1 * cy
    cid[nc] = eid
    return cand, cid, nc + 1


@numba.njit(cache=True, inline="always")
def _edge_hit(f, lft, a0, b0, a1, b1, best):  # pragma: no cover - compiled
    """Where the horizontal ray ``(f, lft)`` meets an edge's front face nearer than ``best``.

    The edge runs ``(a0, b0)-(a1, b1)`` in the camera frame. Returns ``(t, u)``, the distance and
    the position along the edge (0..1); ``t < 0`` when the ray does not meet it.
    """
    ex = a1 - a0
    ey = b1 - b0
    # front faces have cross(P0, E) < 0, so a hit in front needs den < 0
    den = f * ey - lft * ex
    u_num = a0 * lft - b0 * f
    t_num = a0 * ey - b0 * ex
    # one branch for the four conditions: the outcome is hard to predict
    if not ((den < -1e-12) & (u_num <= 0.0) & (u_num >= den) & (t_num > best * den)):
        return -1.0, 0.0
    return t_num / den, u_num / den


@numba.njit(cache=True, inline="always")
def _box_color(boxes, k, box_cols):  # pragma: no cover - compiled
    c = boxes[k, 6]
    if c < 0.0:
        ci = k % box_cols.shape[0]
        return box_cols[ci, 0], box_cols[ci, 1], box_cols[ci, 2]
    p = int(c)
    return np.float32((p >> 16) & 255), np.float32((p >> 8) & 255), np.float32(p & 255)


@numba.njit(cache=True, fastmath=True, error_model="numpy")
def _render_camera(
    out, pose, boxes, view, ground, structures, grid, ceilings, weather
):  # pragma: no cover - compiled
    """Render one frame into ``out`` (``(H, W, 3)`` uint8); returns the number of edges in view.

    The arguments are plain tuples grouped by concept (numba types a tuple in its C dispatcher;
    a named tuple goes through Python and costs 20 us more per call). ``pose`` and ``boxes``
    change per frame; the others are built once per renderer (:class:`CameraRenderer`).

    Args:
        out: the frame to write.
        pose: ``cam_x, cam_y, cam_z, yaw``: the camera's world position (m) and heading (rad).
        boxes: ``veh, veh_cols``: rows of :data:`BOX_COLUMNS` and the style's vehicle colours.
        view: ``ss, rays, col_lo, col_hi, ray_len, max_dist``: the (sub)pixel rays of the camera
            (supersampling, the packed per-ray record, the smallest and largest left/forward slope
            of each column, the ray's length per horizontal metre, the draw distance in m).
        ground: ``rdata, rx0, ry0, rinv, rw, rh, roff, pal``: the town raster (data, origin in m,
            1 / texel size of each level, level sizes and offsets) and the palette of its classes.
        structures: ``edges, e_struct, e_along, e_light, s_height, s_bottom, s_color, s_windows,
            s_vstart, s_vcount, verts, top_light, win_col, floor_h, win_pitch``: the prisms'
            edges (:class:`SceneGeometry`) with their colours and window pattern under the style.
        grid: ``grid_x0, grid_y0, grid_cell, grid_nx, grid_ny, grid_start, grid_edges``: the
            uniform grid of structure edges.
        ceilings: ``c_vstart, c_vcount, c_verts, c_h, c_bbox, ceil_col``: the ceiling polygons,
            heights, bounding boxes and colour.
        weather: ``fx_on, sky, haze_d, haze_col, fog_k, night_col, head_col, head_d0, rayfx,
            wet_cls, sh_data, sh_x0, sh_y0, sh_inv, sh_k, lit_win, lit_col, tex_amp, tex_inv,
            tex_fade``: the effects of the weather (:class:`town_gym.views.camera.weather.KernelEffects`),
            the sky and haze colours and the shadow mask.
    """
    cam_x, cam_y, cam_z, yaw = pose
    veh, veh_cols = boxes
    ss, rays, col_lo, col_hi, ray_len, max_dist = view
    rdata, rx0, ry0, rinv, rw, rh, roff, pal = ground
    (edges, e_struct, e_along, e_light, s_height, s_bottom, s_color, s_windows, s_vstart, s_vcount, verts,
     top_light, win_col, floor_h, win_pitch) = structures
    grid_x0, grid_y0, grid_cell, grid_nx, grid_ny, grid_start, grid_edges = grid
    c_vstart, c_vcount, c_verts, c_h, c_bbox, ceil_col = ceilings
    (fx_on, sky, haze_d, haze_col, fog_k, night_col, head_col, head_d0, rayfx, wet_cls, sh_data, sh_x0, sh_y0,
     sh_inv, sh_k, lit_win, lit_col, tex_amp, tex_inv, tex_fade) = weather
    hs, ws = rays.shape[0], rays.shape[1]
    cy, sy = math.cos(yaw), math.sin(yaw)
    n_edges = edges.shape[0]
    nveh = veh.shape[0]
    # ---------------- 1. visible front-facing edges near the camera ----------------
    seen = np.zeros(n_edges, dtype=np.uint8)
    cand = np.empty((256, 4))  # a0, b0, a1, b1: edge ends in the camera frame (forward, left)
    cid = np.empty(256, dtype=np.int64)  # >= 0 static edge, < 0: -(4 * vehicle + side + 1)
    nc = 0
    gi0 = max(int(math.floor((cam_x - max_dist - grid_x0) / grid_cell)), 0)
    gi1 = min(int(math.floor((cam_x + max_dist - grid_x0) / grid_cell)), grid_nx - 1)
    gj0 = max(int(math.floor((cam_y - max_dist - grid_y0) / grid_cell)), 0)
    gj1 = min(int(math.floor((cam_y + max_dist - grid_y0) / grid_cell)), grid_ny - 1)
    reach = (max_dist + grid_cell) * (max_dist + grid_cell)
    for gj in range(gj0, gj1 + 1):
        for gi in range(gi0, gi1 + 1):
            ccx = grid_x0 + (gi + 0.5) * grid_cell - cam_x
            ccy = grid_y0 + (gj + 0.5) * grid_cell - cam_y
            if ccx * cy + ccy * sy < -grid_cell or ccx * ccx + ccy * ccy > reach:
                continue
            c = gj * grid_nx + gi
            for k in range(grid_start[c], grid_start[c + 1]):
                e = grid_edges[k]
                if seen[e]:
                    continue
                seen[e] = 1
                cand, cid, nc = _push_edge(
                    cand, cid, nc, edges[e, 0], edges[e, 1], edges[e, 2], edges[e, 3], e, cam_x, cam_y, cy, sy
                )
    for q in range(4 * nveh):
        k = q // 4
        side = q % 4
        vx, vy, vyaw, vl, vw = veh[k, 0], veh[k, 1], veh[k, 2], veh[k, 3], veh[k, 4]
        cv, sv = math.cos(vyaw), math.sin(vyaw)
        # corners CCW: rear-right, front-right, front-left, rear-left
        fx0 = (-0.5 * vl, 0.5 * vl, 0.5 * vl, -0.5 * vl)
        fy0 = (-0.5 * vw, -0.5 * vw, 0.5 * vw, 0.5 * vw)
        lx0, ly0 = fx0[side], fy0[side]
        lx1, ly1 = fx0[(side + 1) % 4], fy0[(side + 1) % 4]
        x0 = vx + cv * lx0 - sv * ly0
        y0 = vy + sv * lx0 + cv * ly0
        x1 = vx + cv * lx1 - sv * ly1
        y1 = vy + sv * lx1 + cv * ly1
        cand, cid, nc = _push_edge(cand, cid, nc, x0, y0, x1, y1, -(q + 1), cam_x, cam_y, cy, sy)
    # clip to the near plane, find the column range, drop what is out of view
    near = 0.05
    v_a0 = np.empty(nc)
    v_b0 = np.empty(nc)
    v_a1 = np.empty(nc)
    v_b1 = np.empty(nc)
    v_amin = np.empty(nc)
    v_id = np.empty(nc, dtype=np.int64)
    v_j0 = np.empty(nc, dtype=np.int64)
    v_j1 = np.empty(nc, dtype=np.int64)
    m = 0
    for q in range(nc):
        a0, b0, a1, b1 = cand[q, 0], cand[q, 1], cand[q, 2], cand[q, 3]
        if a0 < near and a1 < near:
            continue
        ca0, cb0, ca1, cb1 = a0, b0, a1, b1
        if ca0 < near:
            t = (near - ca0) / (ca1 - ca0)
            cb0 = cb0 + t * (cb1 - cb0)
            ca0 = near
        elif ca1 < near:
            t = (near - ca1) / (ca0 - ca1)
            cb1 = cb1 + t * (cb0 - cb1)
            ca1 = near
        amin = min(ca0, ca1)
        if amin > max_dist:
            continue
        m0 = cb0 / ca0
        m1 = cb1 / ca1
        mlo = min(m0, m1)
        mhi = max(m0, m1)
        # col_lo, col_hi decrease with the column; first column with col_lo <= mhi
        lo, hi = 0, ws
        while lo < hi:
            mid = (lo + hi) // 2
            if col_lo[mid] <= mhi:
                hi = mid
            else:
                lo = mid + 1
        j0 = lo
        lo, hi = 0, ws
        while lo < hi:  # first column with col_hi < mlo
            mid = (lo + hi) // 2
            if col_hi[mid] < mlo:
                hi = mid
            else:
                lo = mid + 1
        j1 = lo - 1
        if j0 > j1:
            continue
        v_a0[m], v_b0[m], v_a1[m], v_b1[m] = a0, b0, a1, b1
        v_amin[m] = amin
        v_id[m] = cid[q]
        v_j0[m] = j0
        v_j1[m] = j1
        m += 1
    nv = m
    order = np.argsort(v_amin[:nv])
    col_start = np.zeros(ws + 1, dtype=np.int64)
    for q in range(nv):
        for j in range(v_j0[q], v_j1[q] + 1):
            col_start[j + 1] += 1
    for j in range(ws):
        col_start[j + 1] += col_start[j]
    fill = col_start[:-1].copy()
    items = np.empty(col_start[ws], dtype=np.int64)
    v_h = np.empty(nv)
    v_bot = np.zeros(nv)
    col_hmax = np.zeros(ws)
    col_smax = np.full(ws, -1e30)  # steepest slope from the camera to any edge top in the column
    for q in range(nv):
        eid = v_id[q]
        if eid >= 0:
            v_h[q] = s_height[e_struct[eid]]
            v_bot[q] = s_bottom[e_struct[eid]]
        else:
            v_h[q] = veh[(-eid - 1) // 4, 5]
    for r in range(nv):
        q = order[r]
        for j in range(v_j0[q], v_j1[q] + 1):
            items[fill[j]] = q
            fill[j] += 1
            if v_h[q] > col_hmax[j]:
                col_hmax[j] = v_h[q]
            # an edge top below the camera is seen at slopes < 0, whatever its distance
            slope_top = max(v_h[q] - cam_z, 0.0) / v_amin[q]
            if slope_top > col_smax[j]:
                col_smax[j] = slope_top
    # ---------------- 2. per-(sub)pixel shading ----------------
    h_out, w_out = out.shape[0], out.shape[1]
    acc = np.zeros((h_out if ss > 1 else 1, w_out if ss > 1 else 1, 3), dtype=np.float32)
    # ceilings that rays of this frame can reach: not wholly behind the camera nor wholly beside the
    # field of view (a ceiling beyond max_distance is still drawn, as haze, so distance culls none)
    ceils = np.empty(c_h.shape[0], dtype=np.int64)
    n_ceil = 0
    m_left = col_hi[0]  # the largest left/forward slope of any ray
    m_right = col_lo[ws - 1]  # the smallest
    for c in range(c_h.shape[0]):
        ahead = False
        left = True
        right = True
        for v in range(c_vstart[c], c_vstart[c] + c_vcount[c]):
            dx = c_verts[v, 0] - cam_x
            dy = c_verts[v, 1] - cam_y
            fa = dx * cy + dy * sy
            la = -dx * sy + dy * cy
            if fa > 0.0:
                ahead = True
            if fa <= 0.0 or la < m_left * fa:
                left = False
            if fa <= 0.0 or la > m_right * fa:
                right = False
        if ahead and not left and not right:
            ceils[n_ceil] = c
            n_ceil += 1
    inv_pitch = 1.0 / win_pitch
    inv_floor = 1.0 / floor_h
    for ii in range(hs):
        oi = ii // ss
        oj = 0
        sub = 0
        for jj in range(ws):
            f = rays[ii, jj, 0]
            lft = rays[ii, jj, 1]
            s = rays[ii, jj, 2]
            wx = f * cy - lft * sy
            wy = f * sy + lft * cy
            kind = _SKY
            best = 1e30
            if s < 0.0:
                best = rays[ii, jj, 3]
                kind = _GROUND
            hit = -1
            hz = 0.0
            hu = 0.0
            if s > 0.0:
                for ci in range(n_ceil):
                    c = ceils[ci]
                    tc = (c_h[c] - cam_z) / s
                    if tc <= 0.0 or tc >= best:
                        continue
                    px = cam_x + tc * wx
                    py = cam_y + tc * wy
                    if px < c_bbox[c, 0] or px > c_bbox[c, 2] or py < c_bbox[c, 1] or py > c_bbox[c, 3]:
                        continue
                    if _pip(px, py, c_verts, c_vstart[c], c_vcount[c]):
                        best = tc
                        kind = _CEIL
            # rays going up pass over everything beyond the distance where they clear the tallest edge
            bound = best
            if s > 0.0:
                clear = (col_hmax[jj] - cam_z) / s
                if clear < bound:
                    bound = clear
            k_end = col_start[jj + 1] if s <= col_smax[jj] else col_start[jj]  # above the skyline
            for k in range(col_start[jj], k_end):
                q = items[k]
                amin = v_amin[q]
                if amin >= best or amin >= bound:
                    break
                if s > 0.0 and cam_z + s * amin > v_h[q]:
                    continue
                t, u = _edge_hit(f, lft, v_a0[q], v_b0[q], v_a1[q], v_b1[q], best)
                if t < 0.0:
                    continue
                eid = v_id[q]
                height = v_h[q]
                z = cam_z + s * t
                if z >= v_bot[q] and z <= height:
                    best = t
                    kind = _WALL
                    hit = eid
                    hz = z
                    hu = u
                elif z > height and s < 0.0 and v_bot[q] == 0.0:
                    ttop = (height - cam_z) / s
                    if ttop > 0.0 and ttop < best:
                        px = cam_x + ttop * wx
                        py = cam_y + ttop * wy
                        inside = False
                        if eid >= 0:
                            st = e_struct[eid]
                            inside = _pip(px, py, verts, s_vstart[st], s_vcount[st])
                        else:
                            vk = (-eid - 1) // 4
                            ddx = px - veh[vk, 0]
                            ddy = py - veh[vk, 1]
                            cvv, svv = math.cos(veh[vk, 2]), math.sin(veh[vk, 2])
                            lx = ddx * cvv + ddy * svv
                            ly = -ddx * svv + ddy * cvv
                            inside = abs(lx) <= 0.5 * veh[vk, 3] and abs(ly) <= 0.5 * veh[vk, 4]
                        if inside:
                            best = ttop
                            kind = _TOP
                            hit = eid
            if kind == _SKY:
                r, g, b = sky[ii, jj, 0], sky[ii, jj, 1], sky[ii, jj, 2]
            elif kind == _GROUND:
                lv = int(rays[ii, jj, 7])
                inv = rinv[lv]
                gx0 = cam_x + rays[ii, jj, 4] * cy - rays[ii, jj, 5] * sy
                gy0 = cam_y + rays[ii, jj, 4] * sy + rays[ii, jj, 5] * cy
                tx = rays[ii, jj, 8] * cy - rays[ii, jj, 9] * sy
                ty = rays[ii, jj, 8] * sy + rays[ii, jj, 9] * cy
                r = 0.0
                g = 0.0
                b = 0.0
                wet = 0.0
                if lv == 0 and not (fx_on & (FX_TEXTURE | FX_WET)):
                    # Level 0 (three in four ground pixels at 128 x 128) without per-tap effects:
                    # one class byte per tap, and the same colour as the general loop below, bit
                    # for bit (0.5 p + 0.5 p is p exactly); 1.08x faster per frame.
                    ca = 0
                    cb = 0
                    fx = (gx0 + tx - rx0) * inv
                    fy = (gy0 + ty - ry0) * inv
                    if fx >= 0.0 and fy >= 0.0:
                        jx = int(fx)
                        iy = int(fy)
                        if jx < rw[0] and iy < rh[0]:
                            ca = rdata[iy * rw[0] + jx]
                    fx = (gx0 - tx - rx0) * inv
                    fy = (gy0 - ty - ry0) * inv
                    if fx >= 0.0 and fy >= 0.0:
                        jx = int(fx)
                        iy = int(fy)
                        if jx < rw[0] and iy < rh[0]:
                            cb = rdata[iy * rw[0] + jx]
                    if ca == cb:
                        r = 1.0 * pal[ca, 0]
                        g = 1.0 * pal[ca, 1]
                        b = 1.0 * pal[ca, 2]
                    else:
                        r = 0.5 * pal[ca, 0] + 0.5 * pal[cb, 0]
                        g = 0.5 * pal[ca, 1] + 0.5 * pal[cb, 1]
                        b = 0.5 * pal[ca, 2] + 0.5 * pal[cb, 2]
                else:
                    for tap in range(2):
                        sgn = 1.0 if tap == 0 else -1.0
                        fx = (gx0 + sgn * tx - rx0) * inv
                        fy = (gy0 + sgn * ty - ry0) * inv
                        # the same texel fetch as _render_birdview's, written out: an inlined helper
                        # (numba inline="always") made this kernel 2.1-2.6x slower (bench/camera_speed.py)
                        c1, c2, w = 0, 0, 1.0
                        if fx >= 0.0 and fy >= 0.0:
                            jx = int(fx)
                            iy = int(fy)
                            if jx < rw[lv] and iy < rh[lv]:
                                if lv == 0:
                                    c1 = rdata[iy * rw[0] + jx]
                                    c2 = c1
                                else:
                                    q3 = roff[lv] + (iy * rw[lv] + jx) * 3
                                    c1 = rdata[q3]
                                    c2 = rdata[q3 + 1]
                                    w = rdata[q3 + 2] * (1.0 / 255.0)
                        w *= 0.5
                        w2 = 0.5 - w
                        if fx_on & (FX_TEXTURE | FX_WET):  # one branch when both are off
                            if fx_on & FX_TEXTURE:
                                # value noise per texture cell: a hash of the cell, faded on coarse mip levels
                                hx = int(math.floor((gx0 + sgn * tx) * tex_inv)) * 73856093
                                hy = int(math.floor((gy0 + sgn * ty) * tex_inv)) * 19349663
                                hh = ((hx ^ hy) * 83492791) & 0xFFFF
                                nz = (hh * (2.0 / 65535.0) - 1.0) * tex_fade[lv]
                                w = w * (1.0 + tex_amp[c1] * nz)
                                w2 = w2 * (1.0 + tex_amp[c2] * nz)
                            if fx_on & FX_WET:
                                wet += w * wet_cls[c1] + w2 * wet_cls[c2]
                        if lv == 0:  # one class per texel: the second term is 0 * pal[c1]
                            r += w * pal[c1, 0]
                            g += w * pal[c1, 1]
                            b += w * pal[c1, 2]
                        else:
                            r += w * pal[c1, 0] + w2 * pal[c2, 0]
                            g += w * pal[c1, 1] + w2 * pal[c2, 1]
                            b += w * pal[c1, 2] + w2 * pal[c2, 2]
                if fx_on & (FX_SHADOW | FX_NIGHT | FX_WET):
                    if fx_on & FX_SHADOW:
                        sxi = int((gx0 - sh_x0) * sh_inv)
                        syi = int((gy0 - sh_y0) * sh_inv)
                        if sxi >= 0 and syi >= 0 and syi < sh_data.shape[0] and sxi < sh_data.shape[1]:
                            shade = 1.0 - sh_k * (1.0 / 255.0) * sh_data[syi, sxi]
                            r *= shade
                            g *= shade
                            b *= shade
                    if fx_on & FX_NIGHT:
                        hg = rayfx[ii, jj, 1]
                        r *= night_col[0] + hg * head_col[0]
                        g *= night_col[1] + hg * head_col[1]
                        b *= night_col[2] + hg * head_col[2]
                    if fx_on & FX_WET and wet > 0.0:
                        # mirror image: the ray from the camera mirrored below the ground meets the same
                        # column's walls at the same horizontal distances, at height -cam_z - s * t
                        su = -s
                        rbest = (col_hmax[jj] + cam_z) / su  # beyond it the mirrored ray passes over all
                        rq = -1
                        for k in range(col_start[jj], col_start[jj + 1]):
                            q = items[k]
                            if v_amin[q] >= rbest:
                                break
                            t, _ = _edge_hit(f, lft, v_a0[q], v_b0[q], v_a1[q], v_b1[q], rbest)
                            if t < 0.0:
                                continue
                            z = su * t - cam_z
                            if z >= v_bot[q] and z <= v_h[q]:
                                rbest = t
                                rq = q
                        if rq >= 0:
                            eid = v_id[rq]
                            if eid >= 0:
                                st = e_struct[eid]
                                light = e_light[eid]
                                rr = s_color[st, 0] * light
                                rg = s_color[st, 1] * light
                                rb = s_color[st, 2] * light
                            else:
                                rr, rg, rb = _box_color(veh, (-eid - 1) // 4, veh_cols)
                                rr, rg, rb = rr * 0.65, rg * 0.65, rb * 0.65
                            d3 = rbest * ray_len[ii, jj]
                            rh_ = d3 / (d3 + haze_d) if haze_d > 0.0 else 0.0
                            rr += (haze_col[0] - rr) * rh_
                            rg += (haze_col[1] - rg) * rh_
                            rb += (haze_col[2] - rb) * rh_
                        else:
                            rr, rg, rb = rayfx[ii, jj, 3], rayfx[ii, jj, 4], rayfx[ii, jj, 5]
                        mix = rayfx[ii, jj, 2] * wet
                        r += (rr - r) * mix
                        g += (rg - g) * mix
                        b += (rb - b) * mix
                hzf = rays[ii, jj, 6]
                r += (haze_col[0] - r) * hzf
                g += (haze_col[1] - g) * hzf
                b += (haze_col[2] - b) * hzf
            else:
                emis = 0.0
                if kind == _CEIL:
                    r, g, b = ceil_col[0], ceil_col[1], ceil_col[2]
                elif hit >= 0:
                    st = e_struct[hit]
                    light = e_light[hit] if kind == _WALL else top_light
                    r, g, b = s_color[st, 0] * light, s_color[st, 1] * light, s_color[st, 2] * light
                    if kind == _WALL and s_windows[st] and hz > 0.8 * floor_h:
                        fa = (e_along[hit, 0] + hu * e_along[hit, 1]) * inv_pitch  # >= 0
                        fa_n = fa
                        fa -= int(fa)
                        fz = hz * inv_floor
                        fz -= int(fz)
                        # branch-free: the pattern changes from pixel to pixel, a branch mispredicts
                        wm = 1.0 * ((fa > 0.22) & (fa < 0.78) & (fz > 0.3) & (fz < 0.78))
                        r += (win_col[0] * light - r) * wm
                        g += (win_col[1] * light - g) * wm
                        b += (win_col[2] * light - b) * wm
                        if fx_on & FX_NIGHT and wm > 0.0:
                            wid = ((int(fa_n) * 7919 + int(hz * inv_floor) * 104729 + hit * 15485863)
                                   * 2654435761) & 0xFFFF
                            if wid < lit_win * 65536.0:
                                emis = 1.0
                else:
                    vk = (-hit - 1) // 4
                    side = (-hit - 1) % 4
                    light = 0.9 if kind == _TOP else (0.75 if side % 2 == 0 else 0.6)
                    # side windows on car-sized boxes (not on pedestrians, trucks or buses)
                    car = veh[vk, 3] >= CAR_MIN_LENGTH and veh[vk, 5] <= CAR_MAX_HEIGHT
                    if kind == _WALL and car and hz > 0.9 and hz < 1.35 and side % 2 == 1:
                        light *= 0.45
                    r, g, b = _box_color(veh, vk, veh_cols)
                    r, g, b = r * light, g * light, b * light
                if fx_on & FX_NIGHT:
                    # headlights: the ray's cone factor, falling off with the hit's distance
                    hl = rayfx[ii, jj, 0] / (1.0 + (best / head_d0) * (best / head_d0))
                    r *= night_col[0] + hl * head_col[0]
                    g *= night_col[1] + hl * head_col[1]
                    b *= night_col[2] + hl * head_col[2]
                    if emis > 0.0:
                        r, g, b = lit_col[0], lit_col[1], lit_col[2]
                hzf = 0.0
                if haze_d > 0.0:
                    r3 = best * ray_len[ii, jj]
                    hzf = r3 / (r3 + haze_d)
                if fx_on & FX_FOG:
                    hzf = 1.0 - (1.0 - hzf) * math.exp(-fog_k * best * ray_len[ii, jj])
                # structures fade into the haze over the last 30 % of max_distance: no pop-in
                fade = (best - 0.7 * max_dist) / (0.3 * max_dist)
                if fade > hzf:
                    hzf = fade if fade < 1.0 else 1.0
                if hzf > 0.0:
                    r += (haze_col[0] - r) * hzf
                    g += (haze_col[1] - g) * hzf
                    b += (haze_col[2] - b) * hzf
            if ss == 1:
                out[ii, jj, 0] = np.uint8(min(max(r + 0.5, 0.0), 255.0))
                out[ii, jj, 1] = np.uint8(min(max(g + 0.5, 0.0), 255.0))
                out[ii, jj, 2] = np.uint8(min(max(b + 0.5, 0.0), 255.0))
                continue
            acc[oi, oj, 0] += r
            acc[oi, oj, 1] += g
            acc[oi, oj, 2] += b
            sub += 1
            if sub == ss:
                sub = 0
                oj += 1
    if ss == 1:
        return nv
    norm = 1.0 / (ss * ss)
    for i in range(h_out):
        for j in range(w_out):
            for ch in range(3):
                v = acc[i, j, ch] * norm + 0.5
                out[i, j, ch] = 255 if v >= 255.0 else (0 if v <= 0.0 else np.uint8(v))
    return nv


@numba.njit(cache=True)
def _render_birdview(
    out, ego_x, ego_y, ego_yaw, mpp, ego_row, lvl, rdata, rx0, ry0, rinv, rw, rh, roff, pal, boxes, box_cols
):  # pragma: no cover - compiled
    h, w = out.shape[0], out.shape[1]
    c, s = math.cos(ego_yaw), math.sin(ego_yaw)
    for i in range(h):
        fwd = (ego_row - (i + 0.5)) * mpp
        for j in range(w):
            left = ((w / 2.0) - (j + 0.5)) * mpp
            gx = ego_x + c * fwd - s * left
            gy = ego_y + s * fwd + c * left
            fx = (gx - rx0) * rinv[lvl]
            fy = (gy - ry0) * rinv[lvl]
            c1, c2, wgt = 0, 0, 1.0
            if fx >= 0.0 and fy >= 0.0:
                jx = int(fx)
                iy = int(fy)
                if jx < rw[lvl] and iy < rh[lvl]:
                    if lvl == 0:
                        c1 = rdata[iy * rw[0] + jx]
                        c2 = c1
                    else:
                        q3 = roff[lvl] + (iy * rw[lvl] + jx) * 3
                        c1 = rdata[q3]
                        c2 = rdata[q3 + 1]
                        wgt = rdata[q3 + 2] * (1.0 / 255.0)
            r = wgt * pal[c1, 0] + (1.0 - wgt) * pal[c2, 0]
            g = wgt * pal[c1, 1] + (1.0 - wgt) * pal[c2, 1]
            b = wgt * pal[c1, 2] + (1.0 - wgt) * pal[c2, 2]
            out[i, j, 0] = np.uint8(min(r + 0.5, 255.0))
            out[i, j, 1] = np.uint8(min(g + 0.5, 255.0))
            out[i, j, 2] = np.uint8(min(b + 0.5, 255.0))
    _render_birdview_boxes(out, ego_x, ego_y, ego_yaw, mpp, ego_row, boxes, box_cols, True)


class SceneGeometry:
    """Structures and ceilings of a town packed into flat arrays for the kernels, with an edge grid.

    Geometry only: colours come from a style (:meth:`colors`), so one geometry serves every style.

    Args:
        town: the town (reads ``structures``, ``ceilings``, ``bounds``).
    """

    def __init__(self, town: Any) -> None:
        edges, e_struct, e_along, e_normal = [], [], [], []
        heights, kinds, windows, vstart, vcount, verts = [], [], [], [], [], []
        bottoms = []
        n_by_kind: dict[str, int] = {}
        nv = 0
        # ceilings get a fascia: their rim is a wall from the underside up DECK_THICKNESS
        prisms = [(st.kind, st.polygon, float(st.height), 0.0) for st in town.structures]
        prisms += [
            ("deck", c.polygon, float(c.height) + DECK_THICKNESS, float(c.height)) for c in town.ceilings
        ]
        for si, (kind, polygon, height, bottom) in enumerate(prisms):
            poly = ccw(polygon)
            if len(poly) > 2 and np.allclose(poly[0], poly[-1]):
                poly = poly[:-1]
            n = len(poly)
            idx = n_by_kind.get(kind, 0)
            n_by_kind[kind] = idx + 1
            heights.append(height)
            bottoms.append(bottom)
            kinds.append((kind, idx))
            windows.append(1 if kind == "building" and height > 4.0 else 0)
            vstart.append(nv)
            vcount.append(n)
            verts.append(poly)
            nv += n
            along = 0.0
            for k in range(n):
                a, b = poly[k], poly[(k + 1) % n]
                d = b - a
                ln = float(np.hypot(d[0], d[1]))
                if ln < 1e-9:
                    continue
                edges.append((a[0], a[1], b[0], b[1]))
                e_struct.append(si)
                e_along.append((along, ln))
                e_normal.append((d[1] / ln, -d[0] / ln))
                along += ln
        self.edges = np.asarray(edges, dtype=np.float64).reshape(-1, 4)
        self.e_struct = np.asarray(e_struct, dtype=np.int64)
        self.e_along = np.asarray(e_along, dtype=np.float64).reshape(-1, 2)
        self.e_normal = np.asarray(e_normal, dtype=np.float64).reshape(-1, 2)
        self.s_height = np.asarray(heights, dtype=np.float64)
        self.s_bottom = np.asarray(bottoms, dtype=np.float64)
        self.s_kinds = tuple(kinds)
        self.s_windows = np.asarray(windows, dtype=np.uint8)
        self.s_vstart = np.asarray(vstart, dtype=np.int64)
        self.s_vcount = np.asarray(vcount, dtype=np.int64)
        self.verts = np.concatenate(verts).astype(np.float64) if verts else np.zeros((0, 2))
        # edge grid
        xmin, ymin, xmax, ymax = (float(b) for b in town.bounds)
        self.grid_x0, self.grid_y0 = xmin - 50.0, ymin - 50.0
        self.grid_nx = int(math.ceil((xmax - xmin + 100.0) / _GRID_CELL))
        self.grid_ny = int(math.ceil((ymax - ymin + 100.0) / _GRID_CELL))
        cells: list[list[int]] = [[] for _ in range(self.grid_nx * self.grid_ny)]
        for e, (x0, y0, x1, y1) in enumerate(self.edges):
            i0 = max(int((min(x0, x1) - self.grid_x0) // _GRID_CELL), 0)
            i1 = min(int((max(x0, x1) - self.grid_x0) // _GRID_CELL), self.grid_nx - 1)
            j0 = max(int((min(y0, y1) - self.grid_y0) // _GRID_CELL), 0)
            j1 = min(int((max(y0, y1) - self.grid_y0) // _GRID_CELL), self.grid_ny - 1)
            for j in range(j0, j1 + 1):
                for i in range(i0, i1 + 1):
                    cells[j * self.grid_nx + i].append(e)
        self.grid_start = np.cumsum([0] + [len(c) for c in cells]).astype(np.int64)
        self.grid_edges = np.asarray([e for c in cells for e in c], dtype=np.int64)
        # ceilings
        cv, cs, cn, ch, cb = [], [], [], [], []
        n = 0
        for c in town.ceilings:
            p = np.asarray(c.polygon, dtype=np.float64)
            cv.append(p)
            cs.append(n)
            cn.append(len(p))
            ch.append(float(c.height))
            cb.append((p[:, 0].min(), p[:, 1].min(), p[:, 0].max(), p[:, 1].max()))
            n += len(p)
        self.c_verts = np.concatenate(cv) if cv else np.zeros((0, 2))
        self.c_vstart = np.asarray(cs, dtype=np.int64)
        self.c_vcount = np.asarray(cn, dtype=np.int64)
        self.c_h = np.asarray(ch, dtype=np.float64)
        self.c_bbox = np.asarray(cb, dtype=np.float64).reshape(-1, 4)

    def colors(self, style: Style) -> tuple[np.ndarray, np.ndarray]:
        """Per-structure facade colours ``(S, 3)`` and per-edge face brightness ``(E,)`` under a style."""
        s_color = np.asarray(
            [style.structure_color(k, i) for k, i in self.s_kinds], dtype=np.float32
        ).reshape(-1, 3)
        sun = style.sun()
        sh = sun[:2] / max(float(np.hypot(sun[0], sun[1])), 1e-9)
        e_light = style.ambient + (1.0 - style.ambient) * np.maximum(0.0, self.e_normal @ sh)
        return s_color, e_light.astype(np.float32)


class CameraRenderer:
    """Renders the front camera of a car in a town.

    A pure function of (town raster, style, pose, other vehicles): the same inputs give the same
    image, bit for bit.

    Args:
        town: the town (structures and ceilings are read here).
        raster: the town's raster (:func:`town_gym.views.camera.raster.load_or_build_raster`).
        cfg: camera config.
        style: visual style (under a weather: :func:`town_gym.views.camera.weather.apply_weather` of it).
        scene: the town's packed structure geometry, if already built (it is shared between styles).
        weather: the weather whose kernel effects (fog, shadows, wet reflections, headlights) are
            drawn; default ``clear_noon`` (none).
    """

    def __init__(
        self,
        town: Any,
        raster: TownRaster,
        cfg: CameraConfig,
        style: Style,
        scene: SceneGeometry | None = None,
        weather: Weather | None = None,
    ) -> None:
        self.cfg = cfg
        self.weather = weather if weather is not None else WEATHERS["clear_noon"]
        self.town = town
        self.raster = raster
        self.style = style
        self.scene = scene if scene is not None else SceneGeometry(town)
        self.s_color, self.e_light = self.scene.colors(style)
        n = cfg.supersample
        rays = pixel_rays(cfg, n)
        if np.any(rays[..., 0] <= 0.0):
            raise ValueError("camera rays point backwards: reduce |pitch_deg| or the field of view")
        horiz = np.hypot(rays[..., 0], rays[..., 1])
        self.hf = np.ascontiguousarray(rays[..., 0] / horiz)
        self.hl = np.ascontiguousarray(rays[..., 1] / horiz)
        self.slope = np.ascontiguousarray(rays[..., 2] / horiz)
        with np.errstate(divide="ignore"):
            self.tg = np.where(self.slope < 0.0, cfg.z / -self.slope, np.inf)
        finite = np.isfinite(self.tg)
        self.gxv = np.ascontiguousarray(np.where(finite, self.tg * self.hf, 0.0))
        self.gyv = np.ascontiguousarray(np.where(finite, self.tg * self.hl, 0.0))
        self.rinv = 1.0 / (raster.resolution * 2.0 ** np.arange(raster.levels))
        # two taps along the footprint's major axis, each at the level of half of it
        major, minor = footprint_axes(cfg, n)
        half = np.maximum(0.5 * np.hypot(major[..., 0], major[..., 1]), minor)
        with np.errstate(invalid="ignore", divide="ignore"):
            lv = np.floor(np.log2(np.maximum(half, 1e-9) / raster.resolution) + cfg.mip_bias + 0.5)
        tap = np.where(np.isfinite(major), 0.25 * major, 0.0)
        lv = np.where(np.isfinite(lv), lv, raster.levels - 1)
        self.lvl = np.clip(lv, 0, raster.levels - 1).astype(np.int64)
        fx = kernel_effects(
            self.weather,
            style,
            cfg,
            town,
            self.scene,
            {"hf": self.hf, "hl": self.hl, "slope": self.slope, "tg": self.tg},
            raster.levels,
            raster.resolution,
        )
        self.fx = fx
        self.hazeg = fx.ground_haze
        self.sky = fx.sky
        # one packed float32 record per (sub)pixel keeps the per-frame memory traffic low
        self.rays = np.ascontiguousarray(
            np.stack(
                [
                    self.hf,
                    self.hl,
                    self.slope,
                    np.where(finite, self.tg, 1e30),
                    self.gxv,
                    self.gyv,
                    self.hazeg,
                    self.lvl,
                    tap[..., 0],
                    tap[..., 1],
                ],
                axis=-1,
            ).astype(np.float32)
        )
        # length of the ray per metre of horizontal distance, from the slope the kernel reads
        s32 = self.rays[..., 2].astype(np.float64)
        ray_len = np.ascontiguousarray(np.sqrt(1.0 + s32 * s32))
        m = self.hl / self.hf
        col_lo = np.ascontiguousarray(m.min(axis=0))
        col_hi = np.ascontiguousarray(m.max(axis=0))
        self.veh_cols = np.asarray(style.vehicle_colors, dtype=np.float32).reshape(-1, 3)
        # the kernel's arguments but the pose and the boxes, grouped as its docstring lists them
        self._view = (n, self.rays, col_lo, col_hi, ray_len, cfg.max_distance)
        r, sc = raster, self.scene
        # float64: the kernel blends in float64, so the float32 palette's values convert exactly, once
        pal = style.palette().astype(np.float64)
        self._ground = (r.data, r.x0, r.y0, self.rinv, r.widths, r.heights, r.offsets, pal)
        self._structures = (
            sc.edges, sc.e_struct, sc.e_along, self.e_light, sc.s_height, sc.s_bottom, self.s_color,
            sc.s_windows, sc.s_vstart, sc.s_vcount, sc.verts, float(style.top_light()),
            np.asarray(style.window_color, dtype=np.float32), style.floor_height, style.window_spacing,
        )
        self._grid = (
            sc.grid_x0, sc.grid_y0, _GRID_CELL, sc.grid_nx, sc.grid_ny, sc.grid_start, sc.grid_edges
        )
        self._ceilings = (
            sc.c_vstart, sc.c_vcount, sc.c_verts, sc.c_h, sc.c_bbox,
            np.asarray(style.ceiling_color, dtype=np.float32),
        )
        if fx.shadow is not None:
            sh = fx.shadow
            shadow = (sh.data, sh.x0, sh.y0, 1.0 / sh.resolution, fx.shadow_strength)
        else:
            shadow = (np.zeros((1, 1), dtype=np.uint8), 0.0, 0.0, 1.0, 0.0)
        self._weather = (
            fx.fx_on, fx.sky, fx.haze_distance, np.asarray(style.haze_color, dtype=np.float32),
            fx.fog_density, fx.night_col, fx.head_col, fx.head_d0, fx.rayfx, fx.wet_cls, *shadow,
            fx.lit_win, np.asarray(LIT_WINDOW_COLOR, dtype=np.float32), fx.tex_amp, fx.tex_inv, fx.tex_fade,
        )

    def camera_pose(self, x: float, y: float, yaw: float) -> tuple[float, float]:
        """World position of the camera of a car whose centre is at ``(x, y)`` with heading ``yaw``."""
        c, s = math.cos(yaw), math.sin(yaw)
        return x + c * self.cfg.x - s * self.cfg.y, y + s * self.cfg.x + c * self.cfg.y

    def render(
        self,
        x: float,
        y: float,
        yaw: float,
        vehicles: np.ndarray | None = None,
        out: np.ndarray | None = None,
    ) -> np.ndarray:
        """Render one frame.

        Args:
            x: car centre x (world), m.
            y: car centre y (world), m.
            yaw: car heading, rad (CCW from +x).
            vehicles: boxes of other road users, ``(N, 7)`` rows of :data:`BOX_COLUMNS` (or
                ``(N, 5)``: ``x, y, yaw, length, width``, m and rad), drawn at this frame's poses.
            out: optional ``(H, W, 3)`` uint8 array to write into.

        Returns:
            ``(H, W, 3)`` uint8 RGB image.
        """
        cfg = self.cfg
        if out is None:
            out = np.empty((cfg.height, cfg.width, 3), dtype=np.uint8)
        veh = as_boxes(vehicles)
        cx, cy = self.camera_pose(x, y, yaw)
        pose = (cx, cy, cfg.z, float(yaw))
        _render_camera(
            out, pose, (veh, self.veh_cols), self._view, self._ground, self._structures, self._grid,
            self._ceilings, self._weather,
        )
        return out


class BirdviewRenderer:
    """Ego-centred, ego-rotated top-down view: ground, markings, structure footprints, vehicles.

    Forward is up and the car's left is the image's left. The ego centre sits at column
    ``W / 2`` and row ``cfg.birdview_ego_row * H``.

    Args:
        raster: the town's raster.
        cfg: camera config (its ``birdview_*`` fields).
        style: visual style.
        width: image width, px (default ``cfg.birdview_width``).
        height: image height, px (default ``cfg.birdview_height``).
        resolution: m per pixel (default ``cfg.birdview_resolution``).
    """

    def __init__(
        self,
        raster: TownRaster,
        cfg: CameraConfig,
        style: Style,
        width: int | None = None,
        height: int | None = None,
        resolution: float | None = None,
    ) -> None:
        self.raster = raster
        self.width = int(width or cfg.birdview_width)
        self.height = int(height or cfg.birdview_height)
        self.mpp = float(resolution or cfg.birdview_resolution)
        self.ego_row = cfg.birdview_ego_row * self.height
        self.lvl = int(
            np.clip(math.floor(math.log2(self.mpp / raster.resolution) + 0.5), 0, raster.levels - 1)
        )
        self.pal = style.palette()
        self.rinv = 1.0 / (raster.resolution * 2.0 ** np.arange(raster.levels))
        self.ego_color = np.array([[40, 200, 60]], dtype=np.float32)
        self.veh_cols = np.asarray(style.vehicle_colors, dtype=np.float32).reshape(-1, 3)

    def render(
        self,
        x: float,
        y: float,
        yaw: float,
        length: float,
        width: float,
        vehicles: np.ndarray | None = None,
        out: np.ndarray | None = None,
    ) -> np.ndarray:
        """Render the view around a car at ``(x, y, yaw)`` (m, rad) of the given size (m).

        Other vehicles are given as in :meth:`CameraRenderer.render`. Returns ``(H, W, 3)`` uint8.
        """
        if out is None:
            out = np.empty((self.height, self.width, 3), dtype=np.uint8)
        r = self.raster
        ego = as_boxes(np.array([[x, y, yaw, length, width]]))
        _render_birdview(
            out,
            float(x),
            float(y),
            float(yaw),
            self.mpp,
            self.ego_row,
            self.lvl,
            r.data,
            r.x0,
            r.y0,
            self.rinv,
            r.widths,
            r.heights,
            r.offsets,
            self.pal,
            ego,
            self.ego_color,
        )
        if vehicles is not None and len(vehicles):
            _render_birdview_boxes(
                out,
                float(x),
                float(y),
                float(yaw),
                self.mpp,
                self.ego_row,
                as_boxes(vehicles),
                self.veh_cols,
                False,
            )
        return out


@numba.njit(cache=True)
def _render_birdview_boxes(
    out, ego_x, ego_y, ego_yaw, mpp, ego_row, boxes, box_cols, nose
):  # pragma: no cover - compiled
    """Draw oriented boxes (rows of ``BOX_COLUMNS``) into a birdview frame; ``nose`` lightens the front."""
    h, w = out.shape[0], out.shape[1]
    c, s = math.cos(ego_yaw), math.sin(ego_yaw)
    for k in range(boxes.shape[0]):
        bx, by, byaw, bl, bw = boxes[k, 0], boxes[k, 1], boxes[k, 2], boxes[k, 3], boxes[k, 4]
        dx, dy = bx - ego_x, by - ego_y
        fwd = c * dx + s * dy
        left = -s * dx + c * dy
        ci = ego_row - fwd / mpp
        cj = w / 2.0 - left / mpp
        rad = 0.5 * math.hypot(bl, bw) / mpp + 1.0
        cb, sb = math.cos(byaw - ego_yaw), math.sin(byaw - ego_yaw)
        for i in range(max(int(ci - rad), 0), min(int(ci + rad) + 1, h)):
            for j in range(max(int(cj - rad), 0), min(int(cj + rad) + 1, w)):
                pf = (ci - (i + 0.5)) * mpp
                pl = (cj - (j + 0.5)) * mpp
                lx = pf * cb + pl * sb
                ly = -pf * sb + pl * cb
                if abs(lx) <= 0.5 * bl and abs(ly) <= 0.5 * bw:
                    col_r, col_g, col_b = _box_color(boxes, k, box_cols)
                    if nose and lx > 0.3 * bl:  # a lighter nose shows the heading
                        out[i, j, 0] = np.uint8(min(col_r * 0.5 + 127.0, 255.0))
                        out[i, j, 1] = np.uint8(min(col_g * 0.5 + 127.0, 255.0))
                        out[i, j, 2] = np.uint8(min(col_b * 0.5 + 127.0, 255.0))
                    else:
                        out[i, j, 0] = np.uint8(col_r)
                        out[i, j, 1] = np.uint8(col_g)
                        out[i, j, 2] = np.uint8(col_b)
