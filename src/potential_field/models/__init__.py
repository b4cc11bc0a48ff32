"""The five networks of the method (κ, φ, ζ and χ, ψ, ρ), their losses and bilinear reads."""

from potential_field.models.environment import EnvironmentNet
from potential_field.models.inertial import InertialNet
from potential_field.models.motion import FusedMotion, FusionNet, MotionField, MotionNet, fuse_motion
from potential_field.models.social import SocialNet
from potential_field.models.speed import SpeedDistribution, SpeedNet
from potential_field.models.summary import count_parameters

__all__ = [
    "EnvironmentNet",
    "FusedMotion",
    "FusionNet",
    "InertialNet",
    "MotionField",
    "MotionNet",
    "SocialNet",
    "SpeedDistribution",
    "SpeedNet",
    "count_parameters",
    "fuse_motion",
]
