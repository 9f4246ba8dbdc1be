"""The service processes: ``master-hw``, ``master``, ``slave``, ``slave-hw``.

Each has a typed ``main(config)``; ``python -m services.run NAME --config FILE`` and
``teleop run NAME`` start one. They share :class:`~services.procs.runtime.ServiceRuntime`
(transport, presence, counters, telemetry, loop timing, stop handling).
"""

SERVICES = ("master-hw", "master", "slave", "slave-hw")
#: Services that are not part of the control loops.
EXTRA_SERVICES = ("recorder",)
SIDE_OF = {
    "master-hw": "master", "master": "master", "slave": "slave", "slave-hw": "slave",
    "recorder": "system",
}


def required_services(config) -> tuple[str, ...]:
    """The services every loop waits for before tick 0 (the recorder when recording)."""
    recording = config.recorder.sinks.any
    return SERVICES + (("recorder",) if recording else ())
