import numpy as np

from revi.scene.transforms import (
    axis_angle_quaternion,
    canonical_quaternions,
    quaternion_multiply,
    quaternion_to_matrix,
    slerp,
)


def test_slerp_halfway_is_half_the_angle():
    a = axis_angle_quaternion(np.array([0.0, 1.0, 0.0]), np.array(0.0))
    b = axis_angle_quaternion(np.array([0.0, 1.0, 0.0]), np.array(1.2))
    mid = slerp(a, b, np.array(0.5))
    np.testing.assert_allclose(mid, axis_angle_quaternion(np.array([0.0, 1.0, 0.0]), np.array(0.6)))


def test_slerp_takes_the_short_way_round():
    a = axis_angle_quaternion(np.array([0.0, 0.0, 1.0]), np.array(0.2))
    b = -axis_angle_quaternion(np.array([0.0, 0.0, 1.0]), np.array(0.4))
    mid = canonical_quaternions(slerp(a, b, np.array(0.5)))
    np.testing.assert_allclose(mid, axis_angle_quaternion(np.array([0.0, 0.0, 1.0]), np.array(0.3)))


def test_quaternion_product_matches_matrix_product():
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(2, 5, 4))
    lhs = quaternion_to_matrix(quaternion_multiply(a, b))
    rhs = quaternion_to_matrix(a) @ quaternion_to_matrix(b)
    np.testing.assert_allclose(lhs, rhs, atol=1e-12)
