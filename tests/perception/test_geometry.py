"""Geometry helpers of tsm_kg.perception.geometry."""

import numpy as np
import pytest

from tsm_kg.model.frame import Frame, intrinsics, scale_intrinsics
from tsm_kg.perception.geometry import backproject, cam_to_world, color_to_depth_index, depth_in_color, invert_pose, project_points, relative_pose, transform_points


def _frame(color_hw, Kc, depth, Kd, pose=None):
    return Frame(0, 0.0, np.zeros((*color_hw, 3), np.uint8), depth, np.eye(4) if pose is None else pose, Kc, Kd)


def test_colour_to_depth_index_by_hand():
    # colour 8x6 is the depth 4x3 camera at twice the resolution: u_d = round(u / 2 - 0.25)
    Kc = intrinsics(8, 8, 3.5, 2.5)
    Kd = intrinsics(4, 4, 1.5, 1.0)
    cols, rows = color_to_depth_index(Kc, Kd, (8, 6), (4, 3))
    assert cols.tolist() == [0, 0, 1, 1, 2, 2, 3, 3]
    assert rows.tolist() == [0, 0, 1, 1, 2, 2]


def test_depth_in_color_uses_those_indices_and_zero_outside():
    Kc = intrinsics(8, 8, 3.5, 2.5)
    Kd = intrinsics(4, 4, 2.5, 1.0)  # principal point moved: colour columns 6, 7 fall off the right edge
    depth = (np.arange(12, dtype=np.float32).reshape(3, 4) + 1.0)
    out = depth_in_color(_frame((6, 8), Kc, depth, Kd))
    assert out.shape == (6, 8) and out.dtype == np.float32
    # u_d = round(u / 2 + 0.75): 1, 1, 2, 2, 3, 3, 4 (outside), 4 (outside)
    assert out[0].tolist() == [2, 2, 3, 3, 4, 4, 0, 0]
    assert out[5].tolist() == [10, 10, 11, 11, 12, 12, 0, 0]


def test_depth_registered_exactly_on_a_plane():
    """A fronto-parallel square at 2 m before a 5 m wall, depth 64x48 and colour 160x120."""
    Kd = intrinsics(60.0, 60.0, 31.5, 23.5)
    Kc = intrinsics(150.0, 150.0, 79.5, 59.5)

    def render(K, w, h):
        u, v = np.meshgrid(np.arange(w, dtype=float), np.arange(h, dtype=float))
        x, y = (u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1]
        # the square |X| <= 0.4, |Y| <= 0.3 at Z = 2: the ray hits it where |x| <= 0.2, |y| <= 0.15
        inside = (np.abs(x) <= 0.2) & (np.abs(y) <= 0.15)
        return np.where(inside, 2.0, 5.0).astype(np.float32), x, y

    depth, _, _ = render(Kd, 64, 48)
    truth, x, y = render(Kc, 160, 120)
    out = depth_in_color(_frame((120, 160), Kc, depth, Kd))
    # Away from the square's outline (more than one depth pixel) registration is exact.
    margin_x, margin_y = 1.0 / Kd[0, 0], 1.0 / Kd[1, 1]
    far = (np.abs(np.abs(x) - 0.2) > margin_x) & (np.abs(np.abs(y) - 0.15) > margin_y)
    assert far.sum() > 0.8 * far.size
    np.testing.assert_array_equal(out[far], truth[far])
    assert (out == 2.0).sum() == pytest.approx((truth == 2.0).sum(), rel=0.05)


def test_no_depth_gives_zeros():
    K = intrinsics(10, 10, 1.5, 1.5)
    out = depth_in_color(_frame((4, 4), K, None, K))
    assert out.shape == (4, 4) and not out.any()


def test_backproject_then_project_round_trip():
    K = intrinsics(500.0, 480.0, 320.0, 240.0)
    f = _frame((480, 640), K, None, K)
    u = np.array([0.0, 320.0, 639.0])
    v = np.array([0.0, 240.0, 479.0])
    z = np.array([1.0, 2.0, 3.5])
    p = backproject(f, u, v, z)
    assert p[1].tolist() == [0.0, 0.0, 2.0]
    u2, v2, z2 = project_points(K, p)
    np.testing.assert_allclose(u2, u)
    np.testing.assert_allclose(v2, v)
    np.testing.assert_allclose(z2, z)
    u3, _, _ = project_points(K, np.array([[0.0, 0.0, -1.0]]))
    assert np.isnan(u3[0])


def test_poses():
    c, s = np.cos(0.3), np.sin(0.3)
    a2w = np.array([[c, -s, 0, 1.0], [s, c, 0, 2.0], [0, 0, 1, 0.5], [0, 0, 0, 1]])
    b2w = np.eye(4)
    b2w[:3, 3] = [0.0, -1.0, 0.0]
    np.testing.assert_allclose(invert_pose(a2w) @ a2w, np.eye(4), atol=1e-12)
    a2b = relative_pose(a2w, b2w)
    p = np.array([[0.1, 0.2, 0.3]])
    np.testing.assert_allclose(transform_points(b2w, transform_points(a2b, p)), transform_points(a2w, p))
    f = _frame((2, 2), intrinsics(1, 1, 0.5, 0.5), None, intrinsics(1, 1, 0.5, 0.5), pose=a2w)
    np.testing.assert_allclose(cam_to_world(f, np.zeros((1, 3))), [[1.0, 2.0, 0.5]])


def test_scale_intrinsics_keeps_pixel_centres():
    K = intrinsics(100.0, 90.0, 49.5, 39.5)
    K2 = scale_intrinsics(K, 2.0, 2.0)
    assert K2[0, 0] == 200.0 and K2[1, 1] == 180.0 and K2[0, 2] == 99.5 and K2[1, 2] == 79.5


def test_skew_is_rejected():
    K = intrinsics(1, 1, 0, 0)
    K[0, 1] = 0.1
    with pytest.raises(ValueError, match="skew"):
        color_to_depth_index(K, K, (2, 2), (2, 2))
