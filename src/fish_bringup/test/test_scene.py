"""The robot's 3-D scene (fish_bringup.scene).

Frames as the simulator's kinematics, shapes from the vehicle file, messages decodable with
the schemas they carry.
"""

import numpy as np
import pytest
from foxglove_decoding import decode
from scipy.spatial.transform import Rotation

from fish_bringup.scene import (
    FRAMES_TOPIC,
    SCENE_TOPIC,
    RobotScene,
    Truth,
    TruthPairer,
    scene_schema,
)
from fish_sim.core import ForceSwitches, load_vehicle, make_model
from fish_sim.core.frames import LINK_FRAMES

VEHICLE = load_vehicle()


def _decoded(scene, truth, depth_target=None):
    return {topic: decode(*scene_schema(topic), data)
            for topic, data in scene.messages(truth, depth_target)}


def _transforms(message):
    return {t.child_frame_id: t for t in message.transforms}


def _rotation(transform):
    q = transform.rotation
    return Rotation.from_quat([q.x, q.y, q.z, q.w])


def _vector(v):
    return np.array([v.x, v.y, v.z])


@pytest.mark.parametrize("joints", [(0.3, -0.5, 0.4, -0.25), (-0.7, 0.2, -0.6, 0.5)])
def test_link_frames_turn_by_their_joint_angles_about_their_axes(joints):
    scene = RobotScene(VEHICLE)
    truth = Truth(0, np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), np.array(joints))
    frames = _transforms(_decoded(scene, truth)[FRAMES_TOPIC])
    r0, r1, r2, r3 = joints
    # Tail joints turn about base z (the caudal link by r0 + r1), fins about base y.
    expected = {"peduncle_link": (2, r0), "caudal_link": (2, r0 + r1),
                "pectoral_right_link": (1, r2), "pectoral_left_link": (1, r3)}
    for child, (axis, angle) in expected.items():
        rotvec = _rotation(frames[child]).as_rotvec()
        assert rotvec[axis] == pytest.approx(angle, abs=1e-12)
        assert np.delete(rotvec, axis) == pytest.approx([0.0, 0.0], abs=1e-12)
        assert frames[child].parent_frame_id == "base_link"


def test_the_caudal_frame_rides_the_peduncle_tip():
    scene = RobotScene(VEHICLE)
    r0 = 0.6
    truth = Truth(0, np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), np.array([r0, -0.3, 0, 0]))
    frames = _transforms(_decoded(scene, truth)[FRAMES_TOPIC])
    joint = _vector(frames["peduncle_link"].translation)
    tip = _vector(frames["caudal_link"].translation)
    assert joint == pytest.approx(VEHICLE.peduncle_joint_position)
    # One peduncle length behind the joint, swung by r0 (positive: tail to the left, +y).
    length = VEHICLE.peduncle_length
    assert tip - joint == pytest.approx([-length * np.cos(r0), -length * np.sin(r0), 0.0])
    # The fins sit on their shafts, mirror images of each other.
    right = _vector(frames["pectoral_right_link"].translation)
    left = _vector(frames["pectoral_left_link"].translation)
    assert left == pytest.approx(VEHICLE.fin_shaft_position)
    assert right == pytest.approx(left * [1.0, -1.0, 1.0])


def test_frames_follow_a_simulated_state():
    model = make_model("full", VEHICLE, ForceSwitches())
    state = model.initial_state(position=(0.2, -0.1, -0.5), rpy=(0.1, -0.2, 0.7),
                                joints=(0.2, 0.1, -0.3, 0.4))
    for k in range(50):
        state = model.step(state, k * 0.002, 0.002, np.array([0.5, -0.4, 0.3, -0.2]))
    truth = Truth(100_000_000, model.position(state), model.quaternion(state),
                  model.joint_angles(state))
    frames = _decoded(RobotScene(VEHICLE), truth)[FRAMES_TOPIC]
    by_child = _transforms(frames)
    base = by_child["base_link"]
    assert base.parent_frame_id == "world"
    assert _vector(base.translation) == pytest.approx(model.position(state))
    assert _rotation(base).as_matrix() == pytest.approx(
        Rotation.from_quat(model.quaternion(state)).as_matrix())
    assert [t.child_frame_id for t in frames.transforms] == ["base_link", *LINK_FRAMES]
    # The left fin's world orientation is the body's turned about body y by its angle.
    fin_world = _rotation(base) * _rotation(by_child["pectoral_left_link"])
    body_then_fin = Rotation.from_quat(model.quaternion(state)) * Rotation.from_rotvec(
        [0.0, model.joint_angles(state)[3], 0.0])
    assert fin_world.as_matrix() == pytest.approx(body_then_fin.as_matrix())
    for transform in frames.transforms:
        assert (transform.timestamp.seconds, transform.timestamp.nanos) == (0, 100_000_000)


def test_shapes_come_from_the_vehicle_file():
    scene = RobotScene(VEHICLE)
    truth = Truth(2_000_000_001, np.array([1.0, 2.0, -0.3]), np.array([0.0, 0.0, 0.0, 1.0]),
                  np.zeros(4))
    update = _decoded(scene, truth, depth_target=0.38)[SCENE_TOPIC]
    entities = {e.id: e for e in update.entities}
    assert set(entities) == {"body", "peduncle", "caudal_fin", "pectoral_right",
                             "pectoral_left", "depth_target"}
    assert _vector(entities["body"].spheres[0].size) == pytest.approx(
        2 * np.array(VEHICLE.semi_axes))
    caudal = entities["caudal_fin"]
    assert caudal.frame_id == "caudal_link" and caudal.frame_locked
    assert _vector(caudal.cubes[0].size)[[0, 2]] == pytest.approx(
        [VEHICLE.caudal_chord, VEHICLE.caudal_span])
    # The caudal plate's trailing edge is one chord behind the caudal joint.
    assert caudal.cubes[0].pose.position.x - caudal.cubes[0].size.x / 2 == pytest.approx(
        -VEHICLE.caudal_chord)
    fin = entities["pectoral_left"].cubes[0]
    assert (fin.size.x, fin.size.y) == pytest.approx((VEHICLE.fin_chord, VEHICLE.fin_span))
    # The plane of the target: 0.38 m below the surface, under the fish.
    target = entities["depth_target"]
    assert target.frame_id == "world"
    assert _vector(target.cubes[0].pose.position) == pytest.approx([1.0, 2.0, -0.38])
    assert "0.38" in target.texts[0].text
    assert (target.timestamp.seconds, target.timestamp.nanos) == (2, 1)
    no_target = _decoded(scene, truth)[SCENE_TOPIC]
    assert "depth_target" not in {e.id for e in no_target.entities}


def test_truth_is_paired_by_stamp_in_either_order():
    pairer = TruthPairer(backlog=2)
    q = np.array([0.0, 0.0, 0.0, 1.0])
    assert pairer.add_pose(10, [1, 2, 3], q) is None
    assert pairer.add_joints(20, [0.1, 0.2, 0.3, 0.4]) is None
    truth = pairer.add_joints(10, [0.5, 0.6, 0.7, 0.8])
    assert truth.stamp_ns == 10
    assert truth.position == pytest.approx([1, 2, 3])
    assert truth.joints == pytest.approx([0.5, 0.6, 0.7, 0.8])
    truth = pairer.add_pose(20, [4, 5, 6], q)
    assert truth.stamp_ns == 20 and truth.joints == pytest.approx([0.1, 0.2, 0.3, 0.4])
    # A stamp matched once is gone; the backlog forgets the oldest unmatched sample.
    assert pairer.add_joints(10, np.zeros(4)) is None
    for stamp in (30, 40):
        pairer.add_joints(stamp, np.zeros(4))
    assert pairer.add_pose(10, [0, 0, 0], q) is None
    assert pairer.add_pose(40, [0, 0, 0], q).stamp_ns == 40
