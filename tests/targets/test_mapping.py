"""A1 pointing map (paper Sec. II): round trips, frames, unwrapping, endpoint error."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from lbrtrack.errors import ParameterError
from lbrtrack.targets.mapping import (
    A1PointingMapping,
    FrameTransform,
    JointTargetMapping,
    UnmappableTargetError,
)

# Motive's Y-up tracker, its origin 2 m in front of and 0.5 m beside the robot, turned 30 deg.
BASE_FROM_TRACKER = FrameTransform.from_yaw(math.radians(30.0), (2.0, -0.5, 0.1)).compose(
    FrameTransform.optitrack_y_up()
)
MAPPING = A1PointingMapping(
    tip_radius=0.8, tip_height=0.36, zero_azimuth=0.2, base_from_tracker=BASE_FROM_TRACKER
)


@given(st.floats(-3.0, 3.0))
def test_angle_tip_angle_round_trip(theta):
    tip = MAPPING.tip_position(theta)
    assert MAPPING.angle(tip, previous=theta) == pytest.approx(theta, abs=1e-12)


@given(st.floats(-3.0, 3.0), st.floats(0.1, 3.0), st.floats(-1.0, 1.0))
def test_any_point_on_the_ray_maps_to_the_same_angle(theta, distance, height):
    """The tip points at the hand: every hand on the vertical half-plane at that azimuth."""
    a = theta + MAPPING.zero_azimuth
    hand_base = (distance * math.cos(a), distance * math.sin(a), height)
    hand_tracker = BASE_FROM_TRACKER.inverse().apply(hand_base)
    assert MAPPING.angle(hand_tracker, previous=theta) == pytest.approx(theta, abs=1e-9)


def test_tip_sits_on_the_arc_in_the_base_frame():
    for theta in np.linspace(-2.5, 2.5, 11):
        x, y, z = BASE_FROM_TRACKER.apply(MAPPING.tip_position(theta))
        assert math.hypot(x, y) == pytest.approx(0.8, abs=1e-12)
        assert z == pytest.approx(0.36, abs=1e-12)
        assert math.atan2(y, x) == pytest.approx(theta + 0.2, abs=1e-12)


def test_optitrack_y_up_sends_tracker_up_to_base_z():
    up = FrameTransform.optitrack_y_up().apply((0.0, 1.0, 0.0))
    assert up == pytest.approx((0.0, 0.0, 1.0))
    assert FrameTransform.optitrack_y_up().apply((0.0, 0.0, 1.0)) == pytest.approx((0.0, -1.0, 0.0))


def test_transform_inverse_and_quaternion():
    T = FrameTransform.from_quaternion(0.1, -0.3, 0.2, 0.9, (0.3, 0.2, -1.0))
    p = (0.4, -1.2, 2.0)
    assert T.inverse().apply(T.apply(p)) == pytest.approx(p, abs=1e-12)
    yaw = FrameTransform.from_quaternion(0.0, 0.0, math.sin(0.25), math.cos(0.25))
    assert yaw.apply((1.0, 0.0, 0.0)) == pytest.approx((math.cos(0.5), math.sin(0.5), 0.0))


def test_unwrapping_follows_the_previous_target_across_pi():
    m = A1PointingMapping()
    behind_left = (math.cos(3.1), math.sin(3.1), 0.0)
    behind_right = (math.cos(-3.1), math.sin(-3.1), 0.0)
    first = m.angle(behind_left)
    assert first == pytest.approx(3.1)
    # crossing the -x axis continues past pi instead of jumping to -3.1
    assert m.angle(behind_right, previous=first) == pytest.approx(2 * math.pi - 3.1)


def test_hand_on_the_axis_has_no_target():
    with pytest.raises(UnmappableTargetError, match="A1 axis"):
        A1PointingMapping(min_axis_distance=0.05).angle((0.01, 0.02, 1.0))


def test_endpoint_error_is_the_chord():
    m = A1PointingMapping(tip_radius=0.8)
    d = 0.01
    chord = math.dist(m.tip_position(0.3), m.tip_position(0.3 + d))
    assert m.endpoint_error(0.3 + d, 0.3) == pytest.approx(chord, rel=1e-12)
    assert chord == pytest.approx(0.8 * d, rel=1e-4)  # 1 cm at the tip per 12.5 mrad


def test_a1_mapping_is_a_joint_target_mapping():
    assert isinstance(MAPPING, JointTargetMapping)
    assert MAPPING.joints == (0,)
    tip = MAPPING.tip_position((0.4,))
    assert MAPPING.joint_targets(tip, (0.4,)) == pytest.approx((0.4,))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"tip_radius": 0.0}, "tip_radius"),
        ({"tip_radius": math.nan}, "tip_radius"),
        ({"min_axis_distance": -1.0}, "min_axis_distance"),
        ({"base_from_tracker": "identity"}, "FrameTransform"),
    ],
)
def test_bad_mapping_parameters_are_rejected(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        A1PointingMapping(**kwargs)


def test_bad_rotations_are_rejected():
    with pytest.raises(ParameterError, match="orthonormal"):
        FrameTransform(((1.0, 0.1, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)))
    with pytest.raises(ParameterError, match="reflection"):
        FrameTransform(((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, -1.0)))
