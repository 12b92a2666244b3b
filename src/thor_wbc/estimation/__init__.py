"""State estimation (paper Sec. 5.2): pelvis from leg kinematics over the contacts (Eq. 28),
AHRS orientation, steady-state kinematic Kalman filters (Eqs. 29-30), CoM, DCM (Eq. 4) and
centroidal momentum (Eq. 3). ROS-free; the node is :mod:`thor_wbc.nodes.state_estimator`.
"""
from thor_wbc.estimation.config import KALMAN_GROUPS, EstimatorConfig, KalmanNoise
from thor_wbc.estimation.contacts import ContactLatch, requested_mask
from thor_wbc.robot import CONTACT_NAMES, support_phase
from thor_wbc.estimation.errors import ContactNameError, EstimatorConfigError, JointNameError
from thor_wbc.estimation.estimator import (AccelerationInputError, SensorInput, StateEstimate, StateEstimator,
                                           joint_index)
from thor_wbc.estimation.kalman import KinematicKalmanBank, steady_state_gain, steady_state_prior_covariance

__all__ = [
    "AccelerationInputError", "CONTACT_NAMES", "ContactLatch", "ContactNameError", "EstimatorConfig",
    "EstimatorConfigError", "JointNameError", "KALMAN_GROUPS", "KalmanNoise", "KinematicKalmanBank",
    "SensorInput", "StateEstimate", "StateEstimator", "joint_index", "requested_mask",
    "steady_state_gain", "steady_state_prior_covariance", "support_phase",
]
