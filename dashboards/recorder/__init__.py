"""The Rerun side of the recorder: :class:`~dashboards.recorder.sink.RerunSink` (the only
code that logs to Rerun), its sinks (:mod:`dashboards.recorder.sinks`; their settings are
:class:`teleop_records.sink_config.SinkConfig`) and the entity paths of a recording
(:mod:`dashboards.recorder.paths`, documented in ``docs/recording.md``).

The recorder process (:mod:`services.procs.recorder`) calls into it; nothing here imports
``services`` (docs/architecture.md, "Layers").
"""
