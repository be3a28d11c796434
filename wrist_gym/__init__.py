"""wrist-gym: MuJoCo models and Gymnasium environments for wrist tremor-suppression research."""
from .parameters import JOINT_TYPES, HAND_PRESETS, WristParameters, make_parameters
from .wrist import Wrist

__all__ = ["JOINT_TYPES", "HAND_PRESETS", "WristParameters", "Wrist", "make_parameters"]
__version__ = "0.1.0"
