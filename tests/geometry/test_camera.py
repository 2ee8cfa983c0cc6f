"""Camera maths: a hand-worked pixel, the rig's axes, and projection round trips."""

from __future__ import annotations

import math

import torch

from beacon.geometry import invert_rigid, project_points, rig, unproject_depth


def test_rig_axes_point_where_the_views_are_named() -> None:
    intrinsics, cam_to_agent = rig(num_views=4, hfov_deg=90.0, height_m=1.25, size=(112, 112))
    assert intrinsics.shape == (4, 3, 3) and cam_to_agent.shape == (4, 4, 4)
    # Optical axis (camera z) of front, left, back, right in the agent frame.
    expected_forward = [[1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]]
    assert torch.allclose(cam_to_agent[:, :3, 2], torch.tensor(expected_forward, dtype=torch.float32), atol=1e-6)
    # Image down (camera y) is agent −z in every view; translation is the camera height.
    assert torch.allclose(cam_to_agent[:, :3, 1], torch.tensor([0.0, 0.0, -1.0]).expand(4, 3), atol=1e-6)
    assert torch.allclose(cam_to_agent[:, :3, 3], torch.tensor([0.0, 0.0, 1.25]).expand(4, 3))
    # 90° HFOV on 112 px: f = 56, centred principal point.
    assert torch.allclose(intrinsics[0], torch.tensor([[56.0, 0, 56], [0, 56, 56], [0, 0, 1]]))
    rotations = cam_to_agent[:, :3, :3]
    assert torch.allclose(rotations @ rotations.transpose(1, 2), torch.eye(3).expand(4, 3, 3), atol=1e-6)
    assert torch.allclose(torch.linalg.det(rotations), torch.ones(4))


def test_unproject_a_hand_worked_pixel() -> None:
    intrinsics, cam_to_agent = rig(num_views=1, height_m=1.25, size=(4, 4))  # f = 2, c = (2, 2)
    depth = torch.zeros(1, 4, 4)
    depth[0, 0, 3] = 3.0  # row 0, col 3 -> image point (3.5, 0.5)
    points = unproject_depth(depth, intrinsics, cam_to_agent)
    # camera frame: x = (3.5 − 2)/2·3 = 2.25, y = (0.5 − 2)/2·3 = −2.25, z = 3
    # agent frame: forward = z = 3, left = −x = −2.25, up = 1.25 − y = 3.5
    assert torch.allclose(points[0, 0, 3], torch.tensor([3.0, -2.25, 3.5]))
    assert torch.allclose(points[0, 1, 1], torch.tensor([0.0, 0.0, 1.25]))  # invalid pixel: camera centre


def test_left_view_sees_the_agents_left() -> None:
    intrinsics, cam_to_agent = rig(size=(8, 8))
    depth = torch.full((4, 8, 8), 2.0)
    points = unproject_depth(depth, intrinsics, cam_to_agent)
    centre = points[:, 3:5, 3:5].mean(dim=(1, 2))  # mean of the four central pixels: the optical axis
    expected = torch.tensor([[2.0, 0, 1.25], [0, 2.0, 1.25], [-2.0, 0, 1.25], [0, -2.0, 1.25]])
    assert torch.allclose(centre, expected, atol=1e-5)


def test_project_inverts_unproject_batched() -> None:
    intrinsics, cam_to_agent = rig(size=(6, 10), hfov_deg=100.0)
    batch_k = intrinsics.expand(2, 4, 3, 3)
    batch_t = cam_to_agent.expand(2, 4, 4, 4)
    depth = torch.rand(2, 4, 6, 10) * 5 + 0.5
    points = unproject_depth(depth, batch_k, batch_t)  # (2, 4, 6, 10, 3)
    assert points.shape == (2, 4, 6, 10, 3)
    for view in range(4):
        uv, z = project_points(points[:, view].reshape(2, -1, 3), batch_k, batch_t)  # (2, 4, 60, ...)
        cols, rows = torch.meshgrid(torch.arange(10.0), torch.arange(6.0), indexing="xy")
        expected_uv = torch.stack([cols + 0.5, rows + 0.5], -1).reshape(-1, 2)
        assert torch.allclose(uv[:, view], expected_uv.expand(2, -1, -1), atol=1e-3)
        assert torch.allclose(z[:, view], depth[:, view].reshape(2, -1), atol=1e-4)


def test_the_camera_maths_keep_float32_under_a_bf16_autocast() -> None:
    """A bf16 autocast would run the products in bf16: points a centimetre off at a few metres."""
    intrinsics, cam_to_agent = rig(size=(6, 10))
    yawed = cam_to_agent.clone()
    yawed[:, :3, 3] = torch.tensor([0.3, -0.2, 1.25])
    depth = torch.rand(4, 6, 10) * 5 + 0.5
    plain = unproject_depth(depth, intrinsics, yawed)
    plain_uv, plain_z = project_points(plain.reshape(-1, 3), intrinsics, yawed)
    with torch.autocast("cpu", dtype=torch.bfloat16):
        cast = unproject_depth(depth, intrinsics, yawed)
        cast_uv, cast_z = project_points(cast.reshape(-1, 3), intrinsics, yawed)
        inverse = invert_rigid(yawed)
    assert cast.dtype == cast_uv.dtype == inverse.dtype == torch.float32
    for a, b in ((cast, plain), (cast_uv, plain_uv), (cast_z, plain_z), (inverse, invert_rigid(yawed))):
        torch.testing.assert_close(a, b, rtol=0, atol=0)


def test_points_behind_a_camera_have_negative_depth() -> None:
    intrinsics, cam_to_agent = rig()
    _, z = project_points(torch.tensor([[-3.0, 0.0, 1.0]]), intrinsics, cam_to_agent)
    assert z[0, 0] < 0 and z[2, 0] > 0  # behind the front camera, in front of the back camera


def test_invert_rigid_matches_matrix_inverse() -> None:
    angle = 0.7
    transform = torch.eye(4, dtype=torch.float64)
    transform[:3, :3] = torch.tensor(
        [[math.cos(angle), -math.sin(angle), 0], [math.sin(angle), math.cos(angle), 0], [0, 0, 1]]
    )
    transform[:3, 3] = torch.tensor([1.0, -2.0, 0.5])
    assert torch.allclose(invert_rigid(transform), torch.linalg.inv(transform))
