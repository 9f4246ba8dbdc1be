"""The leaf both ``services`` and ``dashboards`` import: the per-tick record schema
(:mod:`~teleop_records.records`), the run summary with its metric helpers and acceptance
bounds (:mod:`~teleop_records.summary`) and the recorder's configuration section
(:mod:`~teleop_records.sink_config`).

It imports ``teleop_core`` and ``sim_hw`` only, never ``services`` or ``dashboards``
(docs/architecture.md, "Layers").
"""
