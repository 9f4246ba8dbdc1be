"""The Rerun side of the recorder service: :class:`RerunSink` (the only code that logs to
Rerun), its sinks (:class:`SinkConfig`) and the entity paths of a recording
(:mod:`services.recorder.paths`, documented in ``docs/recording.md``)."""

from services.recorder.sink import RerunSink
from services.recorder.sinks import SinkConfig

__all__ = ["RerunSink", "SinkConfig"]
