"""Pinhole camera maths and the surround-view rig (docs/geometry.md).

Camera frame: OpenCV (x right, y down, z forward). Depth is z-depth in metres, 0 marks an invalid pixel.
Pixel (row v, col u) is the ray through image coordinates (u + 0.5, v + 0.5); a centred camera has cx = W/2,
cy = H/2. ``cam_to_agent`` maps camera-frame points to the agent frame (x forward, y left, z up).
"""

from __future__ import annotations

import contextlib
import math

import torch

#: Names of the rig's views in order: yaw 0, +90°, 180°, −90° (positive yaw turns left).
VIEW_NAMES: tuple[str, ...] = ("front", "left", "back", "right")

# Camera axes expressed in the agent frame for a camera looking along +x:
# camera x (right) = agent −y, camera y (down) = agent −z, camera z (forward) = agent +x.
_CAMERA_AXES_AT_YAW0 = torch.tensor([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]], dtype=torch.float64)


def pixel_rays(height: int, width: int, intrinsics: torch.Tensor) -> torch.Tensor:
    """Camera-frame rays with z = 1 through every pixel centre.

    intrinsics (..., 3, 3) -> (..., H, W, 3), ray[v, u] = ((u + 0.5 − cx)/fx, (v + 0.5 − cy)/fy, 1).
    """
    dtype, device = intrinsics.dtype, intrinsics.device
    u = torch.arange(width, dtype=dtype, device=device) + 0.5
    v = torch.arange(height, dtype=dtype, device=device) + 0.5
    fx = intrinsics[..., 0, 0, None, None]
    fy = intrinsics[..., 1, 1, None, None]
    cx = intrinsics[..., 0, 2, None, None]
    cy = intrinsics[..., 1, 2, None, None]
    x = (u[None, :] - cx) / fx  # (..., 1, W)
    y = (v[:, None] - cy) / fy  # (..., H, 1)
    x, y = torch.broadcast_tensors(x, y)
    return torch.stack([x, y, torch.ones_like(x)], dim=-1)


def _in_input_precision(device: torch.device) -> contextlib.AbstractContextManager:
    """A context in which an autocast of ``device``'s type is off: the camera maths keep their inputs' precision
    (a bf16 autocast would run their matrix products in bf16, a centimetre off at a few metres)."""
    if torch.amp.is_autocast_available(device.type):
        return torch.autocast(device.type, enabled=False)
    return contextlib.nullcontext()


def transform_points(points: torch.Tensor, transform: torch.Tensor) -> torch.Tensor:
    """Apply a 4×4 rigid transform. points (..., N, 3), transform (..., 4, 4) -> (..., N, 3)."""
    rotation = transform[..., :3, :3]
    translation = transform[..., :3, 3]
    with _in_input_precision(points.device):
        return points @ rotation.transpose(-1, -2) + translation[..., None, :]


def invert_rigid(transform: torch.Tensor) -> torch.Tensor:
    """Inverse of rigid 4×4 transforms (..., 4, 4) using Rᵀ, without a general matrix inverse."""
    rotation_t = transform[..., :3, :3].transpose(-1, -2)
    inverse = torch.zeros_like(transform)
    inverse[..., :3, :3] = rotation_t
    with _in_input_precision(transform.device):
        inverse[..., :3, 3] = -(rotation_t @ transform[..., :3, 3, None])[..., 0]
    inverse[..., 3, 3] = 1.0
    return inverse


def unproject_depth(depth: torch.Tensor, intrinsics: torch.Tensor, cam_to_agent: torch.Tensor) -> torch.Tensor:
    """Agent-frame 3D point of every pixel.

    depth (..., V, H, W) z-depth metres, intrinsics (..., V, 3, 3), cam_to_agent (..., V, 4, 4)
    -> (..., V, H, W, 3). The leading dims (e.g. a batch B) are optional. Invalid pixels (depth 0) come out at
    the camera centre; mask them with ``depth > 0``.
    """
    if depth.shape[:-2] != intrinsics.shape[:-2] or depth.shape[:-2] != cam_to_agent.shape[:-2]:
        raise ValueError(
            f"depth {tuple(depth.shape)}, intrinsics {tuple(intrinsics.shape)} and cam_to_agent "
            f"{tuple(cam_to_agent.shape)} must share their leading (..., V) dims"
        )
    height, width = depth.shape[-2:]
    rays = pixel_rays(height, width, intrinsics.to(depth.dtype))  # (..., V, H, W, 3)
    points_cam = rays * depth[..., None]
    flat = points_cam.reshape(*points_cam.shape[:-3], height * width, 3)
    points = transform_points(flat, cam_to_agent.to(depth.dtype))
    return points.reshape(points_cam.shape)


def project_points(
    points: torch.Tensor, intrinsics: torch.Tensor, cam_to_agent: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Project agent-frame points into every view (the inverse of :func:`unproject_depth`).

    points (..., N, 3), intrinsics (..., V, 3, 3), cam_to_agent (..., V, 4, 4)
    -> uv (..., V, N, 2) continuous image coordinates (pixel col = floor(u), row = floor(v)), and
       z (..., V, N) camera-frame depth; points with z ≤ 0 lie behind the camera (their uv is meaningless).
    """
    agent_to_cam = invert_rigid(cam_to_agent.to(points.dtype))
    points_cam = transform_points(points[..., None, :, :], agent_to_cam)  # (..., V, N, 3)
    z = points_cam[..., 2]
    safe_z = torch.where(z.abs() > 1e-9, z, torch.full_like(z, 1e-9))
    k = intrinsics.to(points.dtype)
    u = k[..., 0, 0, None] * points_cam[..., 0] / safe_z + k[..., 0, 2, None]
    v = k[..., 1, 1, None] * points_cam[..., 1] / safe_z + k[..., 1, 2, None]
    return torch.stack([u, v], dim=-1), z


def rig(
    num_views: int = 4,
    hfov_deg: float = 90.0,
    height_m: float = 1.25,
    size: tuple[int, int] = (112, 112),
    dtype: torch.dtype = torch.float32,
) -> tuple[torch.Tensor, torch.Tensor]:
    """The surround-view rig: ``num_views`` cameras at ``height_m`` with yaws 2πk/V (front, left, back, right).

    Returns intrinsics (V, 3, 3) with square pixels and a centred principal point, and cam_to_agent (V, 4, 4).
    """
    if num_views < 1:
        raise ValueError(f"num_views must be >= 1, got {num_views}")
    if not 0.0 < hfov_deg < 180.0:
        raise ValueError(f"hfov_deg must be in (0, 180), got {hfov_deg}")
    height, width = size
    focal = (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
    intrinsics = torch.tensor(
        [[focal, 0.0, width / 2.0], [0.0, focal, height / 2.0], [0.0, 0.0, 1.0]], dtype=torch.float64
    ).expand(num_views, 3, 3)

    cam_to_agent = torch.zeros(num_views, 4, 4, dtype=torch.float64)
    for k in range(num_views):
        yaw = 2.0 * math.pi * k / num_views
        c, s = math.cos(yaw), math.sin(yaw)
        yaw_rotation = torch.tensor([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]], dtype=torch.float64)
        cam_to_agent[k, :3, :3] = yaw_rotation @ _CAMERA_AXES_AT_YAW0
        cam_to_agent[k, :3, 3] = torch.tensor([0.0, 0.0, height_m], dtype=torch.float64)
        cam_to_agent[k, 3, 3] = 1.0
    return intrinsics.to(dtype).contiguous(), cam_to_agent.to(dtype)
