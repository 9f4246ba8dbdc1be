"""The Rerun side of the recorder service: :class:`RerunSink` (the only code that logs to
Rerun), its sinks (:class:`SinkConfig`) and the entity paths of a recording
(:mod:`services.recorder.paths`, documented in ``docs/recording.md``).

``RerunSink`` is imported lazily: processes that only read the configuration never load rerun.
"""

from services.recorder.sink_config import SinkConfig

__all__ = ["RerunSink", "SinkConfig"]


def __getattr__(name: str):
    if name == "RerunSink":
        from services.recorder.sink import RerunSink

        return RerunSink
    raise AttributeError(name)
