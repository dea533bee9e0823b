"""Every wire schema, in one package. See docs/contract.md."""

from motive.messages.base import DecodeError, Message, decode, encode, from_builtins, to_builtins
from motive.messages.cognition import (
    DriveState,
    ErrorReply,
    GoalActivation,
    MotivationEvent,
    MotivationState,
    NoveltyReply,
    NoveltyRequest,
    PerceivedHuman,
    PerceivedObject,
    Percept,
    PolicyStatus,
    WorldModelError,
)
from motive.messages.robot import (
    CameraInfo,
    Clock,
    ClockAck,
    GripperCommand,
    GripperState,
    Image,
    JointCommand,
    JointState,
    Pose,
    RangeState,
    SayCommand,
)
from motive.messages.sim import SimEvent, SimResetReply, SimResetRequest, SimTruth, TruthObject

__all__ = [
    "CameraInfo", "Clock", "ClockAck", "DecodeError", "DriveState", "ErrorReply", "GoalActivation",
    "GripperCommand", "GripperState", "Image", "JointCommand", "JointState", "Message",
    "MotivationEvent", "MotivationState", "NoveltyReply", "NoveltyRequest", "PerceivedHuman",
    "PerceivedObject", "Percept", "PolicyStatus", "Pose", "RangeState", "SayCommand", "SimEvent",
    "SimResetReply", "SimResetRequest", "SimTruth", "TruthObject", "WorldModelError", "decode",
    "encode", "from_builtins", "to_builtins",
]
