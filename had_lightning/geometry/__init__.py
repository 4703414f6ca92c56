"""Geometry in one place: rotation maps, the 22-joint skeleton, forward kinematics."""

from .kinematics import FKResult, forward_kinematics, global_to_local, offsets_from_positions, rest_positions
from .rotations import (
    axis_angle_to_matrix,
    axis_angle_to_rot6d,
    euler_to_matrix,
    geodesic_angle,
    heading_rotation,
    matrix_to_axis_angle,
    matrix_to_quaternion,
    matrix_to_rot6d,
    mean_rot6d,
    quaternion_to_matrix,
    rot6d_to_axis_angle,
    rot6d_to_matrix,
    rot6d_to_matrix_unnormalised,
    slerp_matrix,
)
from .skeleton import (
    ARMS,
    HANDS,
    JOINT_NAMES,
    LEGS,
    LOWER_BODY,
    MOTION_DIM,
    NUM_JOINTS,
    PARENTS,
    ROOT,
    ROT6D_DIM,
    SPARSE_DIM,
    TORSO,
    TRACKER_NAMES,
    TRACKERS,
    UPPER_BODY,
    Joint,
    joint_feature_index,
)
