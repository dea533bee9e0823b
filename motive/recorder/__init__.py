"""MCAP recording and replay of the bus: :class:`Recorder`, :class:`Player`, :func:`read_info`."""

from motive.recorder.player import Player, PlayStats, recording_prefix, remap_key
from motive.recorder.summary import RecordingInfo, format_info, read_info
from motive.recorder.writer import Recorder, RecorderStats

__all__ = [
    "PlayStats", "Player", "Recorder", "RecorderStats", "RecordingInfo", "format_info",
    "read_info", "recording_prefix", "remap_key",
]
