"""The recorder's benchmarks (``python -m services.recorder.bench``, ``bench_loops``).

The recorder process is :mod:`services.procs.recorder`; everything that logs to or reads
Rerun is in :mod:`dashboards.recorder` and :mod:`dashboards` (docs/architecture.md, "Layers").
"""
