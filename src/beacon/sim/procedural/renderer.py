"""An analytic ray caster in torch: axis-aligned boxes, vertical capped cylinders, floor and ceiling planes.

Rays are built per pixel in the camera frame with z = 1 and rotated into the world, so the hit parameter t is
the z-depth directly. Shading is Lambertian under one directional light plus ambient light, modulated by a
per-object procedural texture (stripes or checks in world coordinates), so appearance is learnable.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F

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


def _box_hits(origin: torch.Tensor, direction: torch.Tensor, lo: torch.Tensor, hi: torch.Tensor, valid: torch.Tensor):
    """Slab test of each tile's rays against that tile's boxes. origin (T, 3), direction (T, R, 3), boxes lo / hi
    (T, N, 3) of which valid (T, N) are real -> t (T, R), box index into N (T, R), axis of the entry face (T, R).

    Worked per axis on (T, N, R) planes: elementwise, and the reductions over the boxes run along a dimension that
    is not the innermost, which torch vectorises."""
    shape = direction.shape[:2]
    if lo.shape[1] == 0:
        return torch.full(shape, NO_HIT), torch.zeros(shape, dtype=torch.long), torch.zeros(shape, dtype=torch.long)
    inverse = 1.0 / torch.where(direction.abs() < 1e-12, torch.full_like(direction, 1e-12), direction)
    entries, far = [], None
    for a in range(3):
        o = origin[:, a, None, None]
        t0 = (lo[:, :, a, None] - o) * inverse[:, None, :, a]  # (T, N, R)
        t1 = (hi[:, :, a, None] - o) * inverse[:, None, :, a]
        entries.append(torch.minimum(t0, t1))
        far = torch.maximum(t0, t1) if far is None else torch.minimum(far, torch.maximum(t0, t1))
    near = torch.maximum(torch.maximum(entries[0], entries[1]), entries[2])
    hit = (far >= near) & (near > 1e-4) & valid[:, :, None]
    t, index = torch.where(hit, near, torch.full_like(near, NO_HIT)).min(dim=1)
    x, y, z = (entry.gather(1, index[:, None])[:, 0] for entry in entries)  # the hit box's entry per axis (T, R)
    axis = torch.where(z > torch.maximum(x, y), 2, torch.where(y > x, 1, 0))  # the first axis of the latest entry
    return t, index, axis


def _cylinder_hits(
    origin: torch.Tensor,
    direction: torch.Tensor,
    centre: torch.Tensor,
    radius: torch.Tensor,
    z: torch.Tensor,
    valid: torch.Tensor,
):
    """Vertical cylinders with top caps, per tile. origin (T, 3), direction (T, R, 3), centre (T, M, 2), radius
    (T, M), z (T, M, 2) (bottom, top), valid (T, M) -> t (T, R), cylinder index into M (T, R), is_cap (T, R) bool.
    Worked on (T, M, R) planes, as ``_box_hits``; written out, not as a matrix product, whose rounding depends on
    the operands' shapes (the images must not depend on the tiling)."""
    shape = direction.shape[:2]
    if centre.shape[1] == 0:
        return torch.full(shape, NO_HIT), torch.zeros(shape, dtype=torch.long), torch.zeros(shape, dtype=torch.bool)
    dx, dy, dz = (d[:, None, :] for d in direction.unbind(dim=2))  # (T, 1, R)
    cx, cy = (c[..., None] for c in centre.unbind(dim=2))  # (T, M, 1)
    bottom, top = (h[..., None] for h in z.unbind(dim=2))
    radius_sq, real = radius[..., None] ** 2, valid[..., None]
    x0, y0, z0 = (o[:, None, None] for o in origin.unbind(dim=1))  # (T, 1, 1)
    ox, oy = x0 - cx, y0 - cy
    a = dx**2 + dy**2
    b = 2.0 * (dx * ox + dy * oy)  # (T, M, R)
    c = (ox**2 + oy**2) - radius_sq
    disc = b * b - 4 * a * c
    root = torch.sqrt(disc.clamp_min(0.0))
    t_side = (-b - root) / (2 * a.clamp_min(1e-12))
    z_side = z0 + t_side * dz
    side_ok = real & (disc >= 0) & (t_side > 1e-4) & (z_side >= bottom) & (z_side <= top)
    t_side = torch.where(side_ok, t_side, torch.full_like(t_side, NO_HIT))
    t_cap = (top - z0) / torch.where(dz.abs() < 1e-12, torch.full_like(dz, 1e-12), dz)
    cap_x, cap_y = x0 + t_cap * dx, y0 + t_cap * dy
    cap_ok = real & (t_cap > 1e-4) & ((cap_x - cx) ** 2 + (cap_y - cy) ** 2 <= radius_sq)
    t_cap = torch.where(cap_ok, t_cap, torch.full_like(t_cap, NO_HIT))
    t, index = torch.minimum(t_side, t_cap).min(dim=1)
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


def _outside_tiles(corners_cam: torch.Tensor, tan_x: torch.Tensor, tan_y: torch.Tensor) -> torch.Tensor:
    """Conservative frustum culling of every tile of every camera. corners (C, N, 8, 3) in each camera's frame,
    the tile edges as tangents of x/z (C, K + 1) and y/z (C, K + 1) of K × K tiles -> (C·K·K, N) True where every
    corner is behind the camera or outside one plane of the tile's frustum; tiles in (camera, row, column) order.

    A plane's test on every corner is its extreme over the corners against 0, so each edge is measured once per
    camera and primitive and shared by the tiles on either side of it."""
    x, y, z = (c[:, :, None, :] for c in corners_cam.unbind(dim=3))  # (C, N, 1, 8)
    behind = (z <= 1e-4).all(3)  # (C, N, 1)
    across_x = x - tan_x[:, None, :, None] * z  # (C, N, K + 1, 8): x - x_edge·z per corner
    across_y = y - tan_y[:, None, :, None] * z
    left, right = across_x.amax(3) < 0, across_x.amin(3) > 0  # all corners left of / right of each edge
    above, below = across_y.amax(3) < 0, across_y.amin(3) > 0
    by_column = behind | left[:, :, :-1] | right[:, :, 1:]  # (C, N, K): a tile's left and right edges
    by_row = above[:, :, :-1] | below[:, :, 1:]
    outside = by_row[:, :, :, None] | by_column[:, :, None, :]  # (C, N, K rows, K columns)
    cameras, primitives, tiles = corners_cam.shape[0], corners_cam.shape[1], tan_x.shape[1] - 1
    return outside.permute(0, 2, 3, 1).reshape(cameras * tiles * tiles, primitives)


def _plane_hits(origin: torch.Tensor, rays: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Where each tile's rays meet the floor (z = 0) and the ceiling (z = WALL_HEIGHT): origin (T, 3), rays (T, R, 3)
    -> t_floor, t_ceiling (T, R), inf where a ray does not go that way."""
    dz = rays[..., 2]
    safe_dz = torch.where(dz.abs() < 1e-12, torch.full_like(dz, 1e-12), dz)
    height = origin[:, 2, None]
    t_floor = torch.where(dz < 0, -height / safe_dz, torch.full_like(dz, NO_HIT))
    t_ceiling = torch.where(dz > 0, (WALL_HEIGHT - height) / safe_dz, torch.full_like(dz, NO_HIT))
    return t_floor, t_ceiling


def _padded_lists(visible: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Per tile, the indices of its visible primitives in ascending order, padded to the longest list.
    visible (T, N) bool -> indices (T, K), real (T, K) bool."""
    longest = int(visible.sum(dim=1).max()) if visible.numel() else 0
    order = torch.sort((~visible).to(torch.uint8), dim=1, stable=True).indices[:, :longest]
    return order, visible.gather(1, order)


class Renderer:
    """Renders a scene's rig views. Converts the scene's primitives to tensors once.

    ``tile`` > 0 splits each view into square tiles of about that many pixels and traces each tile against only
    the primitives inside its frustum (conservative culling: identical images, less work), every tile of every
    view in a few vectorised passes; ``tile=None`` traces every ray against every primitive (the straightforward
    reference). ``render_many`` traces several poses together: the same images as one ``render`` each.
    """

    #: A tracing pass holds whole tiles, at most this many (ray, primitive) pairs of its padded planes and at most
    #: this many rays (bounded memory); more are traced in further passes.
    PAIRS_PER_PASS = 131072
    RAYS_PER_PASS = 65536
    #: What one more pass costs, in the (ray, primitive) pairs traced in the same time.
    PASS_OVERHEAD_PAIRS = 8192

    def __init__(self, scene: Scene, spec: RigSpec = RigSpec(), tile: int | None = 14) -> None:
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
        """The rig at ``pose`` and ``timestep`` (pedestrians move): rgb (V, S, S, 3) uint8, z-depth (V, S, S) in
        metres (0 where nothing is hit), instance ids (V, S, S); ``size`` overrides the spec's image side S."""
        return self.render_many([(pose, timestep)], size)[0]

    def render_many(
        self, shots: Sequence[tuple[Pose, int]], size: int | None = None, depth_only: bool = False
    ) -> list[Observation]:
        """``render`` for each (pose, timestep) of ``shots``, traced together; ``depth_only`` skips the shading:
        the same depth, rgb black and no instance ids."""
        if not shots:
            return []
        side = size or self.spec.size
        views = self.spec.num_views
        intrinsics, cam_to_agent = rig(views, self.spec.hfov_deg, self.spec.height_m, (side, side))
        rays_cam = pixel_rays(side, side, intrinsics)  # (V, H, W, 3)
        rotations, directions, origins = [], [], []
        for pose, _ in shots:
            c, s = np.cos(pose.yaw), np.sin(pose.yaw)
            agent_to_world = torch.tensor([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]], dtype=torch.float32)
            rotation = agent_to_world @ cam_to_agent[:, :3, :3]  # (V, 3, 3) camera -> world
            rotations.append(rotation)
            directions.append(torch.einsum("vhwc,vdc->vhwd", rays_cam, rotation))
            origins.append(torch.tensor([pose.x, pose.y, self.spec.height_m], dtype=torch.float32).expand(views, 3))
        # One camera per shot and view: rotation (C, 3, 3), rays (C, S, S, 3), origin (C, 3).
        rotation, direction, origin = torch.cat(rotations), torch.cat(directions), torch.cat(origins)
        steps = sorted({step for _, step in shots})
        cylinders = self._cylinders(steps)
        camera_step = torch.tensor([steps.index(step) for _, step in shots]).repeat_interleave(views)  # (C,)

        if self.tile:
            hits = self._trace_tiles(
                origin, direction, rotation, intrinsics.repeat(len(shots), 1, 1), cylinders, camera_step
            )
        else:  # one tile per shot holding all its rays, traced against every primitive of its timestep
            shot_origin = origin[::views]
            every_box = torch.ones(len(shots), self.box_min.shape[0], dtype=torch.bool)
            own_cyl = cylinders["step"][None] == camera_step[::views, None]
            hits = self._trace(shot_origin, direction.reshape(len(shots), -1, 3), every_box, own_cyl, cylinders)
        if depth_only:
            t = hits[0].reshape(len(shots), views, side, side)
            depth = torch.where(torch.isfinite(t), t, torch.zeros_like(t))  # as _shade gives it
            black = np.zeros((views, side, side, 3), dtype=np.uint8)
            return [
                Observation(black.copy(), depth[k].numpy(), intrinsics.numpy(), cam_to_agent.numpy())
                for k in range(len(shots))
            ]
        ray_origin = origin.repeat_interleave(side * side, dim=0)
        depth, rgb, inst = self._shade(ray_origin, direction.reshape(-1, 3), *(h.reshape(-1) for h in hits), cylinders)
        depth, inst = depth.view(-1, views, side, side), inst.view(-1, views, side, side).to(torch.int32)
        rgb = (rgb.view(-1, views, side, side, 3).clamp(0, 1) * 255).round().to(torch.uint8)
        classes = {**self.scene.instance_classes, FLOOR_INSTANCE: "floor", CEILING_INSTANCE: "ceiling"}
        return [
            Observation(
                rgb=rgb[k].numpy(),
                depth=depth[k].numpy(),
                intrinsics=intrinsics.numpy(),
                cam_to_agent=cam_to_agent.numpy(),
                instance=inst[k].numpy(),
                instance_classes=dict(classes),
                instance_categories=self.scene.instance_categories,
            )
            for k in range(len(shots))
        ]

    def _cylinders(self, steps: Sequence[int]) -> dict[str, torch.Tensor]:
        """The static cylinders and the pedestrians at each timestep of ``steps``, one set after another; "step"
        (C,) says which of ``steps`` each belongs to."""
        s = self.scene.static
        parts: dict[str, list[np.ndarray]] = {
            k: [] for k in ("centre", "radius", "z", "colour", "pattern", "instance", "step")
        }
        for k, step in enumerate(steps):
            p_centre, p_radius, p_z, p_colour, p_instance = self.scene.pedestrian_primitives(step)
            parts["centre"] += [s.cyl_center, p_centre]
            parts["radius"] += [s.cyl_radius, p_radius]
            parts["z"] += [s.cyl_z, p_z]
            parts["colour"] += [s.cyl_colour, p_colour]
            parts["pattern"] += [s.cyl_pattern, np.zeros(len(p_radius), dtype=np.int64)]
            parts["instance"] += [s.cyl_instance, p_instance]
            parts["step"].append(np.full(len(s.cyl_radius) + len(p_radius), k))
        out = {k: torch.as_tensor(np.concatenate(v)) for k, v in parts.items()}
        for k in ("centre", "radius", "z", "colour"):
            out[k] = out[k].float()
        lo = torch.cat([out["centre"] - out["radius"][:, None], out["z"][:, :1]], dim=1)
        hi = torch.cat([out["centre"] + out["radius"][:, None], out["z"][:, 1:]], dim=1)
        out["corners"] = _box_corners(lo, hi)
        return out

    def _trace_tiles(
        self, origin, directions, rotation, intrinsics, cylinders, camera_step
    ) -> tuple[torch.Tensor, ...]:
        """Cut each camera's image (C, S, S, 3) into tiles, cull each tile's primitives, trace the tiles in batched
        passes. origin (C, 3), rotation and intrinsics (C, 3, 3), camera_step (C,) the timestep set of each camera's
        cylinders. -> the hit record of ``_trace``, each (C, S, S)."""
        cameras, side = directions.shape[0], directions.shape[1]
        count = max(1, round(side / self.tile))  # tiles per image row and column
        tile = -(-side // count)
        padded = count * tile  # the last tiles overhang a ragged image by less than `count` pixels
        if padded != side:  # overhanging rays repeat the edge pixels' rays and are dropped after tracing
            directions = F.pad(directions.permute(0, 3, 1, 2), (0, padded - side, 0, padded - side), mode="replicate")
            directions = directions.permute(0, 2, 3, 1)
        rays = directions.reshape(cameras, count, tile, count, tile, 3).permute(0, 1, 3, 2, 4, 5)
        rays = rays.reshape(cameras * count * count, tile * tile, 3)  # (T, R, 3), tile = (camera, row, column)
        tile_camera = torch.arange(cameras).repeat_interleave(count * count)

        edges = torch.minimum(torch.arange(count + 1, dtype=torch.float32) * tile, torch.tensor(float(side)))
        tan_x = (edges[None] - intrinsics[:, 0, 2, None]) / intrinsics[:, 0, 0, None]  # (C, count + 1): x/z
        tan_y = (edges[None] - intrinsics[:, 1, 2, None]) / intrinsics[:, 1, 1, None]

        # Every ray that is not level meets the floor or the ceiling, so no hit of a tile lies beyond its rays'
        # furthest plane hit (infinite for a tile with a level ray: nothing culled); a primitive whose nearest
        # corner is further (z is the hit parameter t, linear over a box) cannot be seen.
        tile_origin = origin[tile_camera]
        reach = torch.minimum(*_plane_hits(tile_origin, rays)).amax(dim=1)  # (T,)
        reach = (reach * (1 + 1e-4) + 1e-3).view(cameras, count * count, 1)  # with a margin for rounding

        def visible(corners: torch.Tensor) -> torch.Tensor:  # corners (N, 8, 3) -> (T, N)
            in_camera = (corners[None] - origin[:, None, None]) @ rotation[:, None]  # (C, N, 8, 3)
            beyond = (in_camera[..., 2].amin(dim=2)[:, None, :] > reach).flatten(0, 1)  # (C, N) vs (C, K², 1)
            return ~(_outside_tiles(in_camera, tan_x, tan_y) | beyond)

        box_visible = visible(self.box_corners)
        cyl_visible = visible(cylinders["corners"]) & (cylinders["step"][None] == camera_step[tile_camera, None])
        hits = []
        for traced in self._trace(tile_origin, rays, box_visible, cyl_visible, cylinders):  # (T, R) each
            whole = traced.reshape(cameras, count, count, tile, tile).permute(0, 1, 3, 2, 4)
            hits.append(whole.reshape(cameras, padded, padded)[:, :side, :side])
        return tuple(hits)

    def _passes(self, seen: torch.Tensor, rays: int) -> tuple[torch.Tensor, list]:
        """How to cut T tiles into tracing passes against one kind of primitive. A pass pads its tiles' primitive
        lists to its longest, so the tiles go in order of how many primitives they see, and a new pass starts where
        padding the tiles so far to the next tile's count would cost more (ray, primitive) pairs than a pass's own
        overhead (PASS_OVERHEAD_PAIRS), or where the pass would exceed PAIRS_PER_PASS padded pairs or RAYS_PER_PASS
        rays (bounded memory). The rays' arithmetic is the same in any pass. seen (T,) -> the order (T,) and the
        passes' tile counts, in that order (summing to T)."""
        order = torch.argsort(seen, stable=True)
        chunks, tiles, longest = [], 0, 0
        for count in seen[order].tolist():  # ascending: a tile's count is its pass's longest so far
            padding = tiles * rays * (count - longest)
            too_big = (tiles + 1) * rays * count > self.PAIRS_PER_PASS or (tiles + 1) * rays > self.RAYS_PER_PASS
            if tiles and (too_big or padding > self.PASS_OVERHEAD_PAIRS):
                chunks.append(tiles)
                tiles = 0
            tiles, longest = tiles + 1, count
        return order, [*chunks, tiles]

    def _in_passes(self, origin, rays, visible, trace_pass) -> tuple[torch.Tensor, ...]:
        """Trace each tile's rays (T, R, 3) from its origin (T, 3) against its visible primitives of one kind
        (T, N), in the passes of ``_passes``. ``trace_pass(origin, rays, indices, real)`` traces a pass against its
        padded lists (T', K) and gives t, the hit's position in the list and one more field, each (T', R).
        -> t, the hit primitive's index into N and that field, each (T, R)."""
        order, chunks = self._passes(visible.sum(dim=1), rays.shape[1])
        passes = []
        for chunk in order.split(chunks):
            indices, real = _padded_lists(visible[chunk])
            t, position, field = trace_pass(origin[chunk], rays[chunk], indices, real)
            passes.append((t, indices.gather(1, position) if indices.shape[1] else position, field))
        out = []
        for part in zip(*passes, strict=True):
            traced = torch.cat(part)
            in_order = torch.empty_like(traced)
            in_order[order] = traced  # tiles back from the passes' order
            out.append(in_order)
        return tuple(out)

    def _trace(self, origin, rays, box_visible, cyl_visible, cylinders) -> tuple[torch.Tensor, ...]:
        """Trace each tile's rays (T, R, 3) from its origin (T, 3) against its visible boxes (T, N) and cylinders
        (T, M), each kind in its own passes, then the floor and the ceiling. -> t (T, R) (inf where nothing is
        hit), kind (T, R) (0 box, 1 cylinder, 2 floor, 3 ceiling), the hit box's index and entry axis, the hit
        cylinder's index and whether its cap was hit, each (T, R)."""
        t_box, box_index, box_axis = self._in_passes(
            origin, rays, box_visible, lambda o, r, k, real: _box_hits(o, r, self.box_min[k], self.box_max[k], real)
        )
        t_cyl, cyl_index, cyl_cap = self._in_passes(
            origin,
            rays,
            cyl_visible,
            lambda o, r, k, real: _cylinder_hits(
                o, r, cylinders["centre"][k], cylinders["radius"][k], cylinders["z"][k], real
            ),
        )
        t_floor, t_ceiling = _plane_hits(origin, rays)
        t, kind = torch.stack([t_box, t_cyl, t_floor, t_ceiling]).min(dim=0)
        return t, kind, box_index, box_axis, cyl_index, cyl_cap

    def _shade(self, origin, direction, t, kind, box_index, box_axis, cyl_index, cyl_cap, cylinders):
        """Shade traced rays: origin and direction (R, 3) and the hit record of ``_trace``, each (R,).
        -> z-depth (R,) (0 where nothing is hit), linear RGB (R, 3), instance id (R,) (−1 where nothing is hit)."""
        point = origin + t[:, None].clamp(max=1e3) * direction
        room = torch.as_tensor(self.scene.room_at(point[:, :2].numpy()))
        # One material per ray, a row of these tables: each box, each cylinder, the floor outside every room, each
        # room's floor, the ceiling.
        boxes, cyls, rooms = self.box_min.shape[0], cylinders["centre"].shape[0], self.floor_colours.shape[0]
        colour = torch.cat(
            [
                self.box_colour,
                cylinders["colour"],
                torch.full((1, 3), 0.4),
                self.floor_colours,
                torch.tensor([[0.92, 0.92, 0.9]]),
            ]
        )
        long = dict(dtype=torch.long)
        pattern = torch.cat(
            [self.box_pattern, cylinders["pattern"], torch.full((rooms + 1,), 3, **long), torch.zeros(1, **long)]
        )
        instance = torch.cat(
            [
                self.box_instance,
                cylinders["instance"],
                torch.full((rooms + 1,), FLOOR_INSTANCE, **long),
                torch.full((1,), CEILING_INSTANCE, **long),
            ]
        )
        floor = boxes + cyls + 1 + room
        material = torch.where(kind == 0, box_index, torch.where(kind == 1, boxes + cyl_index, floor))
        material = torch.where(kind == 3, colour.shape[0] - 1, material)

        # |normal · LIGHT|: a box face's normal is ∓ its axis, floor, ceiling and cylinder caps face up or down,
        # a cylinder's side faces away from its axis.
        facing = LIGHT[box_axis] * (direction.gather(1, box_axis[:, None])[:, 0] != 0)
        cosine = torch.where(kind == 0, facing, LIGHT[2])
        side = torch.nonzero((kind == 1) & ~cyl_cap)[:, 0]
        if len(side):
            radial = torch.nn.functional.pad(point[side, :2] - cylinders["centre"][cyl_index[side]], (0, 1))
            radial = radial / radial.norm(dim=1, keepdim=True).clamp_min(1e-6)
            cosine[side] = (radial @ LIGHT).abs()
        light = AMBIENT + (1 - AMBIENT) * cosine
        shade = colour[material] * (light * _texture(pattern[material], point))[:, None]
        hit = torch.isfinite(t)
        depth = torch.where(hit, t, torch.zeros_like(t))
        return (
            depth,
            torch.where(hit[:, None], shade, torch.zeros_like(shade)),
            torch.where(hit, instance[material], -1),
        )
