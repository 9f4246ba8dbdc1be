"""The service processes: ``master-hw``, ``master``, ``slave``, ``slave-hw``, ``recorder``
(their names: :mod:`teleop_config.names`).

Each has a typed ``main(config)``; ``python -m services.run NAME --config FILE`` and
``teleop run NAME`` start one. They share :class:`~services.procs.runtime.ServiceRuntime`
(transport, presence, counters, telemetry, loop timing, stop handling).
"""

from teleop_config.names import SERVICES

__all__ = ["required_services"]


def required_services(config) -> tuple[str, ...]:
    """The services every loop waits for before tick 0 (the recorder when recording)."""
    recording = config.recorder.sinks.any
    return SERVICES + (("recorder",) if recording else ())
