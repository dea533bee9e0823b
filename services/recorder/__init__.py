"""The recorder service: records keys of the bus to MCAP for as long as the stack runs."""

from services.recorder.config import RecorderConfig
from services.recorder.service import RecorderService

__all__ = ["RecorderConfig", "RecorderService"]
