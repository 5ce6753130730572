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


def test_body_frame_moves_with_the_observation():
    rng = np.random.default_rng(3)
    obs = _random_joints(rng, (2, 50))
    origin, heading = arm.body_frame(obs)
    local = arm.to_frame(obs, origin, heading)
    np.testing.assert_allclose(arm.from_frame(local, origin, heading), obs, atol=1e-12)
    rot, shift = arm.rot_z(np.asarray(0.9)), np.array([2.0, -1.0, 0.3])
    moved = obs @ rot.T + shift
    origin2, heading2 = arm.body_frame(moved)
    np.testing.assert_allclose(origin2, origin @ rot.T + shift, atol=1e-12)
    np.testing.assert_allclose(np.angle(np.exp(1j * (heading2 - heading))), 0.9, atol=1e-12)
    np.testing.assert_allclose(arm.to_frame(moved, origin2, heading2), local, atol=1e-12)
    # in its own frame the mean horizontal arm direction is +x
    mean_arm = (local[:, :, 1] + local[:, :, 2] - 2 * local[:, :, 0]).mean(axis=1)
    np.testing.assert_allclose(mean_arm[:, 1], 0.0, atol=1e-12)
    assert (mean_arm[:, 0] > 0).all()
