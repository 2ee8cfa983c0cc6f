"""An analytic ray caster in torch: axis-aligned boxes, vertical capped cylinders, floor and ceiling planes.

Rays are built per pixel in the camera frame with z = 1 and rotated into the world, so the hit parameter t is
the z-depth directly. Shading is Lambertian under one directional light plus ambient light, modulated by a
per-object procedural texture (stripes or checks in world coordinates), so appearance is learnable.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from beacon.geometry import pixel_rays, rig
from beacon.sim.procedural.layout import WALL_HEIGHT
from beacon.sim.procedural.scene import Scene
from beacon.sim.protocol import Observation, Pose

LIGHT = torch.tensor([0.35, 0.25, 0.9]) / torch.tensor([0.35, 0.25, 0.9]).norm()
AMBIENT = 0.45
FLOOR_INSTANCE = -2
CEILING_INSTANCE = -3
NO_HIT = float("inf")


@dataclass(frozen=True)
class RigSpec:
    """The camera rig: number of views, horizontal FOV, camera height and image side in pixels."""

    num_views: int = 4
    hfov_deg: float = 90.0
    height_m: float = 1.25
    size: int = 112


def _box_hits(origin: torch.Tensor, direction: torch.Tensor, lo: torch.Tensor, hi: torch.Tensor):
    """Slab test. origin (3,), direction (R, 3), boxes (N, 3) -> t (R,), box index (R,), hit axis (R,)."""
    inverse = 1.0 / torch.where(direction.abs() < 1e-12, torch.full_like(direction, 1e-12), direction)
    t0 = (lo[None] - origin) * inverse[:, None]  # (R, N, 3)
    t1 = (hi[None] - origin) * inverse[:, None]
    near_axes = torch.minimum(t0, t1)
    near, axis = near_axes.max(dim=2)  # entry t and the axis of the entry face
    far = torch.maximum(t0, t1).min(dim=2).values
    valid = (far >= near) & (near > 1e-4)
    near = torch.where(valid, near, torch.full_like(near, NO_HIT))
    t, index = near.min(dim=1) if near.shape[1] else (torch.full(direction.shape[:1], NO_HIT), None)
    if index is None:
        return t, torch.zeros_like(t, dtype=torch.long), torch.zeros_like(t, dtype=torch.long)
    return t, index, axis.gather(1, index[:, None])[:, 0]


def _cylinder_hits(
    origin: torch.Tensor, direction: torch.Tensor, centre: torch.Tensor, radius: torch.Tensor, z: torch.Tensor
):
    """Vertical cylinders with top caps. -> t (R,), index (R,), is_cap (R,) bool."""
    rays = direction.shape[0]
    if centre.shape[0] == 0:
        return torch.full((rays,), NO_HIT), torch.zeros(rays, dtype=torch.long), torch.zeros(rays, dtype=torch.bool)
    offset = origin[:2] - centre  # (M, 2)
    a = (direction[:, :2] ** 2).sum(dim=1, keepdim=True)  # (R, 1)
    b = 2.0 * direction[:, :2] @ offset.T  # (R, M)
    c = (offset**2).sum(dim=1)[None] - radius[None] ** 2
    disc = b * b - 4 * a * c
    root = torch.sqrt(disc.clamp_min(0.0))
    t_side = (-b - root) / (2 * a.clamp_min(1e-12))
    z_side = origin[2] + t_side * direction[:, 2:3]
    side_ok = (disc >= 0) & (t_side > 1e-4) & (z_side >= z[None, :, 0]) & (z_side <= z[None, :, 1])
    t_side = torch.where(side_ok, t_side, torch.full_like(t_side, NO_HIT))
    dz = torch.where(direction[:, 2:3].abs() < 1e-12, torch.full_like(direction[:, 2:3], 1e-12), direction[:, 2:3])
    t_cap = (z[None, :, 1] - origin[2]) / dz
    cap_xy = origin[:2] + t_cap[..., None] * direction[:, None, :2]
    cap_ok = (t_cap > 1e-4) & (((cap_xy - centre[None]) ** 2).sum(dim=2) <= radius[None] ** 2)
    t_cap = torch.where(cap_ok, t_cap, torch.full_like(t_cap, NO_HIT))
    t_both = torch.minimum(t_side, t_cap)
    t, index = t_both.min(dim=1)
    is_cap = t_cap.gather(1, index[:, None])[:, 0] <= t_side.gather(1, index[:, None])[:, 0]
    return t, index, is_cap


def _texture(pattern: torch.Tensor, point: torch.Tensor) -> torch.Tensor:
    """Brightness factor in [0.75, 1] from a pattern id (0 plain, 1 stripes, 2 checks, 3 fine stripes)."""
    stripes = 0.5 + 0.5 * torch.sin(point[:, 2] * 18.0 + (point[:, 0] + point[:, 1]) * 2.0)
    checks = (torch.floor(point[:, 0] * 5) + torch.floor(point[:, 1] * 5) + torch.floor(point[:, 2] * 5)) % 2
    fine = 0.5 + 0.5 * torch.sin((point[:, 0] - point[:, 1]) * 30.0)
    value = torch.ones_like(stripes)
    value = torch.where(pattern == 1, 0.75 + 0.25 * stripes, value)
    value = torch.where(pattern == 2, 0.78 + 0.22 * checks, value)
    return torch.where(pattern == 3, 0.8 + 0.2 * fine, value)


def _box_corners(lo: torch.Tensor, hi: torch.Tensor) -> torch.Tensor:
    """(N, 3), (N, 3) -> (N, 8, 3) corners."""
    bits = torch.tensor([[i >> 2 & 1, i >> 1 & 1, i & 1] for i in range(8)], dtype=torch.bool)
    return torch.where(bits[None], hi[:, None], lo[:, None])


def _outside_tile(corners_cam: torch.Tensor, bounds: tuple[float, float, float, float]) -> torch.Tensor:
    """Conservative frustum culling. corners (N, 8, 3) in the camera frame, tile bounds (x0, x1, y0, y1) as
    tangents (x/z, y/z) -> (N,) True where every corner is outside one plane of the tile's frustum."""
    x, y, z = corners_cam.unbind(dim=2)
    x0, x1, y0, y1 = bounds
    return (
        (z <= 1e-4).all(1)
        | (x - x0 * z < 0).all(1)
        | (x - x1 * z > 0).all(1)
        | (y - y0 * z < 0).all(1)
        | (y - y1 * z > 0).all(1)
    )


class Renderer:
    """Renders a scene's rig views. Converts the scene's primitives to tensors once.

    ``tile`` > 0 splits each view into square tiles of that many pixels and traces each tile against only the
    primitives inside its frustum (conservative culling: identical images, less work); ``tile=None`` traces
    every ray against every primitive (the straightforward reference).
    """

    def __init__(self, scene: Scene, spec: RigSpec = RigSpec(), tile: int | None = 56) -> None:
        self.scene = scene
        self.spec = spec
        self.tile = tile
        s = scene.static
        self.box_min = torch.as_tensor(s.box_min, dtype=torch.float32)
        self.box_max = torch.as_tensor(s.box_max, dtype=torch.float32)
        self.box_colour = torch.as_tensor(s.box_colour, dtype=torch.float32)
        self.box_pattern = torch.as_tensor(s.box_pattern)
        self.box_instance = torch.as_tensor(s.box_instance)
        self.box_corners = _box_corners(self.box_min, self.box_max)
        self.floor_colours = torch.as_tensor(scene.floor_colours, dtype=torch.float32)

    def render(self, pose: Pose, timestep: int = 0, size: int | None = None) -> Observation:
        side = size or self.spec.size
        views = self.spec.num_views
        intrinsics, cam_to_agent = rig(views, self.spec.hfov_deg, self.spec.height_m, (side, side))
        c, s = np.cos(pose.yaw), np.sin(pose.yaw)
        agent_to_world = torch.tensor([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]], dtype=torch.float32)
        rays_cam = pixel_rays(side, side, intrinsics)  # (V, H, W, 3)
        rotation = agent_to_world @ cam_to_agent[:, :3, :3]  # (V, 3, 3) camera -> world
        directions = torch.einsum("vhwc,vdc->vhwd", rays_cam, rotation)
        origin = torch.tensor([pose.x, pose.y, self.spec.height_m], dtype=torch.float32)
        cylinders = self._cylinders(timestep)

        if not self.tile or side <= self.tile:  # small images: one pass over every ray and primitive is cheapest
            every_box, every_cyl = torch.arange(self.box_min.shape[0]), torch.arange(cylinders["centre"].shape[0])
            d, colour, i = self._trace(origin, directions.reshape(-1, 3), every_box, every_cyl, cylinders)
            depth, rgb, inst = d.view(views, side, side), colour.view(views, side, side, 3), i.view(views, side, side)
        else:
            depth = torch.zeros(views, side, side)
            rgb = torch.zeros(views, side, side, 3)
            inst = torch.full((views, side, side), -1, dtype=torch.long)
            for v in range(views):
                for r0 in range(0, side, self.tile):
                    for c0 in range(0, side, self.tile):
                        r1, c1 = min(r0 + self.tile, side), min(c0 + self.tile, side)
                        boxes, cyl = self._visible(origin, rotation[v], intrinsics[v], (r0, r1, c0, c1), cylinders)
                        rays = directions[v, r0:r1, c0:c1].reshape(-1, 3)
                        d, colour, i = self._trace(origin, rays, boxes, cyl, cylinders)
                        depth[v, r0:r1, c0:c1] = d.view(r1 - r0, c1 - c0)
                        rgb[v, r0:r1, c0:c1] = colour.view(r1 - r0, c1 - c0, 3)
                        inst[v, r0:r1, c0:c1] = i.view(r1 - r0, c1 - c0)
        return Observation(
            rgb=(rgb.clamp(0, 1) * 255).round().to(torch.uint8).numpy(),
            depth=depth.numpy(),
            intrinsics=intrinsics.numpy(),
            cam_to_agent=cam_to_agent.numpy(),
            instance=inst.numpy().astype(np.int32),
            instance_classes={**self.scene.instance_classes, FLOOR_INSTANCE: "floor", CEILING_INSTANCE: "ceiling"},
            instance_categories=self.scene.instance_categories,
        )

    def _cylinders(self, timestep: int) -> dict[str, torch.Tensor]:
        s = self.scene.static
        p_centre, p_radius, p_z, p_colour, p_instance = self.scene.pedestrian_primitives(timestep)
        centre = torch.as_tensor(np.concatenate([s.cyl_center, p_centre]), dtype=torch.float32)
        radius = torch.as_tensor(np.concatenate([s.cyl_radius, p_radius]), dtype=torch.float32)
        z = torch.as_tensor(np.concatenate([s.cyl_z, p_z]), dtype=torch.float32)
        lo = torch.cat([centre - radius[:, None], z[:, :1]], dim=1)
        hi = torch.cat([centre + radius[:, None], z[:, 1:]], dim=1)
        return {
            "centre": centre,
            "radius": radius,
            "z": z,
            "corners": _box_corners(lo, hi),
            "colour": torch.as_tensor(np.concatenate([s.cyl_colour, p_colour]), dtype=torch.float32),
            "pattern": torch.as_tensor(np.concatenate([s.cyl_pattern, np.zeros(len(p_radius), dtype=np.int64)])),
            "instance": torch.as_tensor(np.concatenate([s.cyl_instance, p_instance])),
        }

    def _visible(self, origin, rotation, intrinsics, pixels, cylinders):
        """Indices of boxes and cylinders that may appear in a tile of one view."""
        r0, r1, c0, c1 = pixels
        fx, fy, cx, cy = intrinsics[0, 0], intrinsics[1, 1], intrinsics[0, 2], intrinsics[1, 2]
        bounds = (float((c0 - cx) / fx), float((c1 - cx) / fx), float((r0 - cy) / fy), float((r1 - cy) / fy))
        boxes = ~_outside_tile((self.box_corners - origin) @ rotation, bounds)
        cyl = ~_outside_tile((cylinders["corners"] - origin) @ rotation, bounds)
        return torch.nonzero(boxes).flatten(), torch.nonzero(cyl).flatten()

    def _trace(self, origin, direction, boxes, cyl_subset, cylinders):
        """Trace rays (R, 3) against the given box and cylinder subsets, the floor and the ceiling.
        -> z-depth (R,) (0 where nothing is hit), linear RGB (R, 3), instance id (R,)."""
        rays = direction.shape[0]
        t_box, box_hit, box_axis = _box_hits(origin, direction, self.box_min[boxes], self.box_max[boxes])
        box_index = boxes[box_hit] if len(boxes) else box_hit
        t_cyl, cyl_hit, cyl_cap = _cylinder_hits(
            origin,
            direction,
            cylinders["centre"][cyl_subset],
            cylinders["radius"][cyl_subset],
            cylinders["z"][cyl_subset],
        )
        cyl_index = cyl_subset[cyl_hit] if len(cyl_subset) else cyl_hit
        dz = direction[:, 2]
        safe_dz = torch.where(dz.abs() < 1e-12, torch.full_like(dz, 1e-12), dz)
        t_floor = torch.where(dz < 0, -origin[2] / safe_dz, torch.full_like(dz, NO_HIT))
        t_ceiling = torch.where(dz > 0, (WALL_HEIGHT - origin[2]) / safe_dz, torch.full_like(dz, NO_HIT))
        t, kind = torch.stack([t_box, t_cyl, t_floor, t_ceiling], dim=1).min(dim=1)
        point = origin + t[:, None].clamp(max=1e3) * direction

        normal = torch.zeros(rays, 3)
        base = torch.zeros(rays, 3)
        pattern = torch.zeros(rays, dtype=torch.long)
        inst = torch.full((rays,), -1, dtype=torch.long)
        if len(boxes):
            is_box = kind == 0
            axis_normal = torch.nn.functional.one_hot(box_axis, 3).float() * -torch.sign(direction)
            normal = torch.where(is_box[:, None], axis_normal, normal)
            base = torch.where(is_box[:, None], self.box_colour[box_index], base)
            pattern = torch.where(is_box, self.box_pattern[box_index], pattern)
            inst = torch.where(is_box, self.box_instance[box_index], inst)
        if len(cyl_subset):
            is_cyl = kind == 1
            radial = torch.nn.functional.pad(point[:, :2] - cylinders["centre"][cyl_index], (0, 1))
            radial = radial / radial.norm(dim=1, keepdim=True).clamp_min(1e-6)
            cyl_normal = torch.where(cyl_cap[:, None], torch.tensor([0.0, 0.0, 1.0]), radial)
            normal = torch.where(is_cyl[:, None], cyl_normal, normal)
            base = torch.where(is_cyl[:, None], cylinders["colour"][cyl_index], base)
            pattern = torch.where(is_cyl, cylinders["pattern"][cyl_index], pattern)
            inst = torch.where(is_cyl, cylinders["instance"][cyl_index], inst)
        is_floor, is_ceiling = kind == 2, kind == 3
        room = torch.as_tensor(self.scene.room_at(point[:, :2].numpy()))
        floor_colour = torch.where((room >= 0)[:, None], self.floor_colours[room.clamp_min(0)], torch.tensor(0.4))
        normal = torch.where(is_floor[:, None], torch.tensor([0.0, 0.0, 1.0]), normal)
        base = torch.where(is_floor[:, None], floor_colour, base)
        pattern = torch.where(is_floor, torch.full_like(pattern, 3), pattern)
        inst = torch.where(is_floor, torch.full_like(inst, FLOOR_INSTANCE), inst)
        normal = torch.where(is_ceiling[:, None], torch.tensor([0.0, 0.0, -1.0]), normal)
        base = torch.where(is_ceiling[:, None], torch.tensor([0.92, 0.92, 0.9]), base)
        inst = torch.where(is_ceiling, torch.full_like(inst, CEILING_INSTANCE), inst)

        light = AMBIENT + (1 - AMBIENT) * (normal @ LIGHT).abs()
        shade = base * (light * _texture(pattern, point))[:, None]
        hit = torch.isfinite(t)
        depth = torch.where(hit, t, torch.zeros_like(t))
        return depth, torch.where(hit[:, None], shade, torch.zeros_like(shade)), torch.where(hit, inst, -1)
