import numpy as np

from hrcplan.human import arm


def _random_joints(rng, shape=(7,)):
    return rng.normal(0.0, 0.3, shape + (3, 3))


def test_bone_vectors_are_unit_and_round_trip():
    rng = np.random.default_rng(0)
    joints = _random_joints(rng, (4, 5))
    bones = arm.bone_vectors(joints)
    assert bones.shape == (4, 5, 6)
    np.testing.assert_allclose(np.linalg.norm(bones.reshape(4, 5, 2, 3), axis=-1), 1.0, atol=1e-12)
    lengths = arm.bone_lengths(joints)
    back = np.stack([arm.reconstruct(joints[i, j, 0], bones[i, j], *lengths[i, j])
                     for i in range(4) for j in range(5)]).reshape(joints.shape)
    np.testing.assert_allclose(back, joints, atol=1e-12)


def test_reconstruct_keeps_anthropometric_lengths_exact():
    rng = np.random.default_rng(1)
    bones = rng.normal(size=(20, 50, 6)) * rng.uniform(0.2, 3.0, (20, 50, 1))  # not unit vectors
    joints = arm.reconstruct(np.array([0.8, 0.0, 0.4]), bones, 0.31, 0.26)
    assert joints.shape == (20, 50, 3, 3)
    np.testing.assert_allclose(arm.bone_lengths(joints), np.broadcast_to([0.31, 0.26], (20, 50, 2)), atol=1e-6)
    np.testing.assert_allclose(joints[..., 0, :], np.broadcast_to([0.8, 0.0, 0.4], (20, 50, 3)))


def test_measure_lengths_is_the_median():
    rng = np.random.default_rng(2)
    joints = arm.reconstruct(np.zeros(3), rng.normal(size=(101, 6)), 0.3, 0.25)
    joints[::10, 2] += 0.5  # outliers on a tenth of the frames
    upper, fore = arm.measure_lengths(joints)
    assert abs(upper - 0.3) < 1e-9 and abs(fore - 0.25) < 1e-9


def test_arm_segments_endpoints_and_radii():
    joints = np.array([[0.0, 0, 0], [0, 0, -0.3], [-0.27, 0, -0.3]])
    ends, radii = arm.arm_segments(joints[None], 0.05, 0.04, 0.05)
    assert ends.shape == (1, 2, 2, 3)
    np.testing.assert_allclose(ends[0, 0], joints[:2])
    np.testing.assert_allclose(ends[0, 1], joints[1:])
    np.testing.assert_allclose(radii, [0.10, 0.09])
