"""The free-space cue on a synthetic box scene rendered by an independent ray caster."""

from __future__ import annotations

import numpy as np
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


def front_cue(size: int = 48, with_box: bool = True, **kwargs) -> torch.Tensor:
    intrinsics, cam_to_agent = rig(num_views=1, height_m=HEIGHT, size=(size, size))
    depth = torch.from_numpy(render_front_depth(size, with_box)).float()[None]
    return freespace_from_depth(depth, intrinsics, cam_to_agent, GRID, **kwargs)


def rows_for(x_lo: float, x_hi: float) -> slice:
    centres = GRID.cell_centers()[:, 0, 0]
    rows = torch.nonzero((centres > x_lo) & (centres < x_hi)).flatten()
    return slice(int(rows.min()), int(rows.max()) + 1)


CENTRE_COLUMNS = slice(30, 34)  # cell centres y ∈ {0.3, 0.1, −0.1, −0.3}


def test_cue_is_in_unit_interval_with_the_grid_shape() -> None:
    cue = front_cue()
    assert cue.shape == (GRID.size, GRID.size)
    assert cue.min() >= 0 and cue.max() <= 1


def test_floor_between_camera_and_box_is_free() -> None:
    cue = front_cue()
    assert torch.all(cue[rows_for(1.5, 3.15), CENTRE_COLUMNS] == 1.0)


def test_box_face_and_its_shadow_are_not_free() -> None:
    cue = front_cue()
    assert torch.all(cue[rows_for(3.25, 3.5), CENTRE_COLUMNS] == 0.0)  # hits only: the box front, cell [3.2, 3.4)
    assert torch.all(cue[rows_for(3.9, 6.3), CENTRE_COLUMNS] == 0.0)  # hidden behind the box
    assert torch.all(cue[rows_for(-6.4, -0.2), :] == 0.0)  # behind the only camera
    open_floor = front_cue(with_box=False)  # the same cells without the box are seen free
    assert torch.all(open_floor[rows_for(3.25, 3.5), CENTRE_COLUMNS] == 1.0)
    assert torch.all(open_floor[rows_for(3.9, 6.3), CENTRE_COLUMNS] > 0.0)


def test_batched_equals_per_sample_and_stride_sees_a_subset() -> None:
    intrinsics, cam_to_agent = rig(num_views=1, height_m=HEIGHT, size=(32, 32))
    depth = torch.from_numpy(render_front_depth(32)).float()[None]
    single = freespace_from_depth(depth, intrinsics, cam_to_agent, GRID)
    empty = torch.zeros_like(depth)
    batched = freespace_from_depth(
        torch.stack([depth, empty]), intrinsics.expand(2, 1, 3, 3), cam_to_agent.expand(2, 1, 4, 4), GRID
    )
    assert torch.equal(batched[0], single) and torch.all(batched[1] == 0)
    strided = freespace_from_depth(depth, intrinsics, cam_to_agent, GRID, pixel_stride=2)
    assert torch.all((strided > 0) <= (single > 0))  # fewer rays observe no new cells


def test_invalid_depth_is_ignored() -> None:
    intrinsics, cam_to_agent = rig(num_views=1, height_m=HEIGHT, size=(32, 32))
    depth = torch.from_numpy(render_front_depth(32)).float()[None]
    corrupted = depth.clone()
    corrupted[0, :4] = float("nan")  # top rows: above the horizon, nothing was hit there anyway
    corrupted[0, :4, :2] = float("inf")
    assert torch.equal(
        freespace_from_depth(corrupted, intrinsics, cam_to_agent, GRID),
        freespace_from_depth(depth, intrinsics, cam_to_agent, GRID),
    )
