"""Exact pinhole geometry of the front camera.

Frames (see ``docs/architecture.md``): world x east, y north, z up; vehicle x forward, y left,
z up, origin at the car's bounding-box centre on the ground. The camera sits at
``(cfg.x, cfg.y, cfg.z)`` in the vehicle frame and looks along vehicle +x, pitched by
``cfg.pitch_deg`` (negative: down). Its axes in the vehicle frame are

    forward F = (cos p, 0, sin p),   left L = (0, 1, 0),   up U = (-sin p, 0, cos p)

Image coordinates are continuous: column ``u`` grows to the right and row ``v`` downwards; pixel
``(row i, column j)`` covers ``[j, j+1) x [i, i+1)``, so its centre is ``(j + 0.5, i + 0.5)``.
The principal point is the image centre ``(W/2, H/2)``, pixels are square and

    f = (W / 2) / tan(hfov / 2),   u = W/2 - f * (P.L) / (P.F),   v = H/2 - f * (P.U) / (P.F)

for a point ``P`` relative to the camera. A point to the left of the car (vehicle +y) lands at
``u < W/2``: the image is not mirrored.
"""

from __future__ import annotations

import math

import numpy as np

from town_gym.views.camera.config import CameraConfig


def camera_axes(cfg: CameraConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return the camera's forward, left and up unit vectors in the vehicle frame."""
    p = math.radians(cfg.pitch_deg)
    fwd = np.array([math.cos(p), 0.0, math.sin(p)])
    left = np.array([0.0, 1.0, 0.0])
    up = np.array([-math.sin(p), 0.0, math.cos(p)])
    return fwd, left, up


def project_vehicle(points: np.ndarray, cfg: CameraConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Project points given in the vehicle frame to image coordinates.

    Args:
        points: ``(N, 3)`` (or ``(N, 2)``, taken at ground level z = 0) points in the vehicle
            frame, m.
        cfg: camera config.

    Returns:
        ``(u, v, depth)``: continuous column and row (pixels, see the module docstring) and the
        depth along the optical axis (m). Points with ``depth <= 0`` are behind the camera; their
        ``u, v`` are NaN.
    """
    pts = np.atleast_2d(np.asarray(points, dtype=np.float64))
    if pts.shape[1] == 2:
        pts = np.column_stack([pts, np.zeros(len(pts))])
    if pts.shape[1] != 3:
        raise ValueError(f"points must be (N, 2) or (N, 3), got shape {pts.shape}")
    rel = pts - np.array([cfg.x, cfg.y, cfg.z])
    fwd, left, up = camera_axes(cfg)
    depth = rel @ fwd
    with np.errstate(divide="ignore", invalid="ignore"):
        u = cfg.width / 2.0 - cfg.focal * (rel @ left) / depth
        v = cfg.height / 2.0 - cfg.focal * (rel @ up) / depth
    behind = depth <= 0.0
    u[behind] = np.nan
    v[behind] = np.nan
    return u, v, depth


def world_to_vehicle(points: np.ndarray, pose: tuple[float, float, float]) -> np.ndarray:
    """Express world points in the vehicle frame of a car at ``pose = (x, y, yaw)``.

    Args:
        points: ``(N, 2)`` or ``(N, 3)`` world points, m (z is kept).
        pose: car centre ``x, y`` (m) and heading ``yaw`` (rad, CCW from +x).

    Returns:
        Points of the same shape in the vehicle frame.
    """
    pts = np.atleast_2d(np.asarray(points, dtype=np.float64)).copy()
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = pts[:, 0] - x, pts[:, 1] - y
    pts[:, 0] = c * dx + s * dy
    pts[:, 1] = -s * dx + c * dy
    return pts


def project_world(
    points: np.ndarray, pose: tuple[float, float, float], cfg: CameraConfig
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Project world points (``(N, 2)`` on the ground or ``(N, 3)``) seen from a car at ``pose``.

    Returns:
        ``(u, v, depth)`` as :func:`project_vehicle`.
    """
    return project_vehicle(world_to_vehicle(points, pose), cfg)


def ground_row(distance: float | np.ndarray, cfg: CameraConfig) -> float | np.ndarray:
    """Image row (continuous) of a ground point straight ahead at horizontal ``distance`` from the camera.

    ``v = H/2 - f * (-d sin p - h cos p) / (d cos p - h sin p)`` with ``h = cfg.z`` and
    ``p`` the pitch; it tends to :func:`horizon_row` as ``d`` grows.

    Args:
        distance: horizontal distance ahead of the camera mount, m.
        cfg: camera config.
    """
    d = np.asarray(distance, dtype=np.float64)
    p = math.radians(cfg.pitch_deg)
    h = cfg.z
    depth = d * math.cos(p) - h * math.sin(p)
    up = -d * math.sin(p) - h * math.cos(p)
    v = cfg.height / 2.0 - cfg.focal * up / depth
    return float(v) if v.ndim == 0 else v


def horizon_row(cfg: CameraConfig) -> float:
    """Image row (continuous) of the horizon: ``H/2 + f * tan(pitch)`` (above the centre looking down)."""
    return cfg.height / 2.0 + cfg.focal * math.tan(math.radians(cfg.pitch_deg))


def pixel_rays(cfg: CameraConfig, supersample: int | None = None) -> np.ndarray:
    """Unit ray directions in the vehicle frame for every (sub)pixel.

    Args:
        cfg: camera config.
        supersample: samples per pixel along each axis (default ``cfg.supersample``); sample
            ``(a, b)`` of pixel ``(i, j)`` sits at ``(j + (b + 0.5) / n, i + (a + 0.5) / n)``.

    Returns:
        ``(H * n, W * n, 3)`` float64 unit vectors.
    """
    n = cfg.supersample if supersample is None else supersample
    us = (np.arange(cfg.width * n) + 0.5) / n
    vs = (np.arange(cfg.height * n) + 0.5) / n
    uu, vv = np.meshgrid(us, vs)
    left = -(uu - cfg.width / 2.0) / cfg.focal
    up = -(vv - cfg.height / 2.0) / cfg.focal
    fwd, lvec, uvec = camera_axes(cfg)
    d = fwd[None, None, :] + left[..., None] * lvec[None, None, :] + up[..., None] * uvec[None, None, :]
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def ground_lookup(cfg: CameraConfig, supersample: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Ground intersection of every (sub)pixel ray, in the vehicle frame.

    Returns:
        ``(points, footprint)``: ``(Hn, Wn, 2)`` ground points x, y relative to the car centre
        (NaN for rays at or above the horizon) and ``(Hn, Wn)`` the longer side of one
        (sub)pixel's ground footprint, m (NaN above the horizon): isotropic mip-mapping picks the
        level from it, so that no ground feature is thinner than a texel of the level sampled.
    """
    n = cfg.supersample if supersample is None else supersample

    def hit(du: float, dv: float) -> np.ndarray:
        us = (np.arange(cfg.width * n) + 0.5 + du) / n
        vs = (np.arange(cfg.height * n) + 0.5 + dv) / n
        uu, vv = np.meshgrid(us, vs)
        fwd, lvec, uvec = camera_axes(cfg)
        left = -(uu - cfg.width / 2.0) / cfg.focal
        up = -(vv - cfg.height / 2.0) / cfg.focal
        d = fwd[None, None, :] + left[..., None] * lvec[None, None, :] + up[..., None] * uvec[None, None, :]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(d[..., 2] < 0.0, cfg.z / -d[..., 2], np.nan)
        return np.stack([cfg.x + t * d[..., 0], cfg.y + t * d[..., 1]], axis=-1)

    g = hit(0.0, 0.0)
    gu = hit(0.5, 0.0) - hit(-0.5, 0.0)
    gv = hit(0.0, 0.5) - hit(0.0, -0.5)
    return g, np.maximum(np.hypot(gu[..., 0], gu[..., 1]), np.hypot(gv[..., 0], gv[..., 1]))


def footprint_axes(cfg: CameraConfig, supersample: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Ground footprint of every (sub)pixel as its major-axis vector and minor-axis length.

    Returns:
        ``(major, minor)``: ``(Hn, Wn, 2)`` the longer of the footprint's two edge vectors in the
        vehicle frame (m) and ``(Hn, Wn)`` the length of the shorter one (m); NaN above the horizon.
    """
    n = cfg.supersample if supersample is None else supersample
    fwd, lvec, uvec = camera_axes(cfg)

    def hit(du: float, dv: float) -> np.ndarray:
        us = (np.arange(cfg.width * n) + 0.5 + du) / n
        vs = (np.arange(cfg.height * n) + 0.5 + dv) / n
        uu, vv = np.meshgrid(us, vs)
        left = -(uu - cfg.width / 2.0) / cfg.focal
        up = -(vv - cfg.height / 2.0) / cfg.focal
        d = fwd[None, None, :] + left[..., None] * lvec[None, None, :] + up[..., None] * uvec[None, None, :]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(d[..., 2] < 0.0, cfg.z / -d[..., 2], np.nan)
        return np.stack([t * d[..., 0], t * d[..., 1]], axis=-1)

    gu = hit(0.5, 0.0) - hit(-0.5, 0.0)
    gv = hit(0.0, 0.5) - hit(0.0, -0.5)
    lu, lv = np.hypot(gu[..., 0], gu[..., 1]), np.hypot(gv[..., 0], gv[..., 1])
    major = np.where((lu >= lv)[..., None], gu, gv)
    return major, np.minimum(lu, lv)
