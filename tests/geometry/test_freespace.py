"""The free-space cue on a synthetic box scene rendered by an independent ray caster, for both counting methods
(every ray; each image column once), against a per-pixel Python loop, and the two methods against each other."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from beacon.geometry import BEVGrid, freespace_from_depth, rig

HEIGHT = 1.25
BOX_MIN = np.array([3.22, -0.6, 0.0])  # a 2 m tall box straight ahead: taller than the camera, so it shadows
BOX_MAX = np.array([3.8, 0.6, 2.0])
GRID = BEVGrid(6.4, 0.2)


def render_front_depth(size: int, with_box: bool = True) -> np.ndarray:
    """z-depth of a front camera (f = size/2, centred) over an infinite floor and one box; 0 where nothing."""
    depth = np.zeros((size, size))
    f = c = size / 2
    for v in range(size):
        for u in range(size):
            x_cam, y_cam = (u + 0.5 - c) / f, (v + 0.5 - c) / f
            direction = np.array([1.0, -x_cam, -y_cam])  # agent frame, per unit of camera z
            origin = np.array([0.0, 0.0, HEIGHT])
            hits = []
            if direction[2] < 0:
                hits.append(-HEIGHT / direction[2])
            with np.errstate(divide="ignore", invalid="ignore"):
                t1, t2 = (BOX_MIN - origin) / direction, (BOX_MAX - origin) / direction
            near, far = np.nanmax(np.minimum(t1, t2)), np.nanmin(np.maximum(t1, t2))
            if with_box and near <= far and near > 0:
                hits.append(near)
            depth[v, u] = min(hits) if hits else 0.0
    return depth


METHODS = pytest.mark.parametrize("method", ["rays", "columns"])


def front_cue(size: int = 48, with_box: bool = True, **kwargs) -> torch.Tensor:
    intrinsics, cam_to_agent = rig(num_views=1, height_m=HEIGHT, size=(size, size))
    depth = torch.from_numpy(render_front_depth(size, with_box)).float()[None]
    return freespace_from_depth(depth, intrinsics, cam_to_agent, GRID, **kwargs)


def rows_for(x_lo: float, x_hi: float) -> slice:
    centres = GRID.cell_centers()[:, 0, 0]
    rows = torch.nonzero((centres > x_lo) & (centres < x_hi)).flatten()
    return slice(int(rows.min()), int(rows.max()) + 1)


CENTRE_COLUMNS = slice(30, 34)  # cell centres y ∈ {0.3, 0.1, −0.1, −0.3}


@METHODS
def test_cue_is_in_unit_interval_with_the_grid_shape(method: str) -> None:
    cue = front_cue(method=method)
    assert cue.shape == (GRID.size, GRID.size)
    assert cue.min() >= 0 and cue.max() <= 1


@METHODS
def test_floor_between_camera_and_box_is_free(method: str) -> None:
    cue = front_cue(method=method)
    assert torch.all(cue[rows_for(1.5, 3.15), CENTRE_COLUMNS] == 1.0)


@METHODS
def test_box_face_and_its_shadow_are_not_free(method: str) -> None:
    cue = front_cue(method=method)
    assert torch.all(cue[rows_for(3.25, 3.5), CENTRE_COLUMNS] == 0.0)  # hits only: the box front, cell [3.2, 3.4)
    assert torch.all(cue[rows_for(3.9, 6.3), CENTRE_COLUMNS] == 0.0)  # hidden behind the box
    assert torch.all(cue[rows_for(-6.4, -0.2), :] == 0.0)  # behind the only camera
    open_floor = front_cue(with_box=False, method=method)  # the same cells without the box are seen free
    assert torch.all(open_floor[rows_for(3.25, 3.5), CENTRE_COLUMNS] == 1.0)
    assert torch.all(open_floor[rows_for(3.9, 6.3), CENTRE_COLUMNS] > 0.0)


@METHODS
def test_batched_equals_per_sample_and_stride_sees_a_subset(method: str) -> None:
    intrinsics, cam_to_agent = rig(num_views=1, height_m=HEIGHT, size=(32, 32))
    depth = torch.from_numpy(render_front_depth(32)).float()[None]
    single = freespace_from_depth(depth, intrinsics, cam_to_agent, GRID, method=method)
    empty = torch.zeros_like(depth)
    batched = freespace_from_depth(
        torch.stack([depth, empty]), intrinsics.expand(2, 1, 3, 3), cam_to_agent.expand(2, 1, 4, 4), GRID, method=method
    )
    assert torch.equal(batched[0], single) and torch.all(batched[1] == 0)
    strided = freespace_from_depth(depth, intrinsics, cam_to_agent, GRID, pixel_stride=2, method=method)
    assert torch.all((strided > 0) <= (single > 0))  # fewer rays observe no new cells


@METHODS
def test_invalid_depth_is_ignored(method: str) -> None:
    intrinsics, cam_to_agent = rig(num_views=1, height_m=HEIGHT, size=(32, 32))
    depth = torch.from_numpy(render_front_depth(32)).float()[None]
    corrupted = depth.clone()
    corrupted[0, :4] = float("nan")  # top rows: above the horizon, nothing was hit there anyway
    corrupted[0, :4, :2] = float("inf")
    assert torch.equal(
        freespace_from_depth(corrupted, intrinsics, cam_to_agent, GRID, method=method),
        freespace_from_depth(depth, intrinsics, cam_to_agent, GRID, method=method),
    )


def naive_cue(depth: np.ndarray, intrinsics: np.ndarray, cam_to_agent: np.ndarray, grid: BEVGrid) -> np.ndarray:
    """The module docstring's definition, pixel by pixel and sample by sample (one view)."""
    size, step = grid.size, grid.cell_m / 2
    free, hit = np.zeros((size, size)), np.zeros((size, size))

    def cell(xy):
        i, j = math.floor((grid.extent_m - xy[0]) / grid.cell_m), math.floor((grid.extent_m - xy[1]) / grid.cell_m)
        return (i, j) if 0 <= i < size and 0 <= j < size else None

    origin = cam_to_agent[:3, 3]
    for v in range(depth.shape[0]):
        for u in range(depth.shape[1]):
            d = depth[v, u]
            if d <= 0:
                continue
            ray = np.array(
                [(u + 0.5 - intrinsics[0, 2]) / intrinsics[0, 0], (v + 0.5 - intrinsics[1, 2]) / intrinsics[1, 1], 1]
            )
            point = cam_to_agent[:3, :3] @ (ray * d) + origin
            hit_cell = cell(point[:2])
            if hit_cell is not None:
                (free if point[2] <= 0.1 else hit)[hit_cell] += 1
            length = np.linalg.norm(point[:2] - origin[:2])
            k = 0
            while (k + 0.5) * step < length:
                sample = origin + (k + 0.5) * step / length * (point - origin)
                c = cell(sample[:2])
                if c is not None and c != hit_cell and 0.0 <= sample[2] <= 2.0:
                    free[c] += 1
                k += 1
    observed = free + hit
    return np.where(observed > 0, free / np.maximum(observed, 1), 0.0)


@METHODS
def test_both_methods_match_a_per_pixel_loop(method: str) -> None:
    grid = BEVGrid(3.2, 0.2)
    intrinsics, cam_to_agent = rig(num_views=1, height_m=HEIGHT, size=(16, 16))
    depth = torch.from_numpy(render_front_depth(16)).float()[None]
    expected = naive_cue(
        depth[0].double().numpy(), intrinsics[0].double().numpy(), cam_to_agent[0].double().numpy(), grid
    )
    cue = freespace_from_depth(depth, intrinsics, cam_to_agent, grid, method=method)
    assert np.abs(cue.double().numpy() - expected).max() < 1e-6


def test_columns_equal_rays_on_rendered_surround_views() -> None:
    from beacon.sim.procedural import ProceduralSimulator

    sim = ProceduralSimulator(scenes={"train": 2, "val": 1}, observations_per_scene={"train": 1, "val": 1})
    depths, intrinsics, cams = [], [], []
    for scene_id in sim.scene_ids("train"):
        group = next(iter(sim.episodes(scene_id)))
        observation = sim.render(scene_id, group[0].start, group[0].timestep)
        depths.append(torch.as_tensor(observation.depth, dtype=torch.float32))
        intrinsics.append(torch.as_tensor(observation.intrinsics, dtype=torch.float32))
        cams.append(torch.as_tensor(observation.cam_to_agent, dtype=torch.float32))
    depth, k, cam = torch.stack(depths), torch.stack(intrinsics), torch.stack(cams)
    for stride in (1, 2):
        rays = freespace_from_depth(depth, k, cam, GRID, pixel_stride=stride, method="rays")
        columns = freespace_from_depth(depth, k, cam, GRID, pixel_stride=stride, method="columns")
        assert rays.gt(0).sum() > 500
        assert (rays - columns).abs().max() < 1e-6


def test_a_pitched_rig_is_counted_by_rays() -> None:
    intrinsics, cam_to_agent = rig(num_views=1, height_m=HEIGHT, size=(32, 32))
    pitch = 0.2
    tilt = torch.tensor([[1, 0, 0], [0, math.cos(pitch), -math.sin(pitch)], [0, math.sin(pitch), math.cos(pitch)]])
    pitched = cam_to_agent.clone()
    pitched[0, :3, :3] = cam_to_agent[0, :3, :3] @ tilt  # about the camera's x axis: looks down a little
    depth = torch.from_numpy(render_front_depth(32)).float()[None]
    with pytest.raises(ValueError, match="level cameras"):
        freespace_from_depth(depth, intrinsics, pitched, GRID, method="columns")
    assert torch.equal(
        freespace_from_depth(depth, intrinsics, pitched, GRID),
        freespace_from_depth(depth, intrinsics, pitched, GRID, method="rays"),
    )
