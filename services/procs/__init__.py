"""The service processes: ``master-hw``, ``master``, ``slave``, ``slave-hw``.

Each has a typed ``main(config)``; ``python -m services.run NAME --config FILE`` and
``teleop run NAME`` start one. They share :class:`~services.procs.runtime.ServiceRuntime`
(transport, presence, counters, telemetry, loop timing, stop handling).
"""

SERVICES = ("master-hw", "master", "slave", "slave-hw")
SIDE_OF = {"master-hw": "master", "master": "master", "slave": "slave", "slave-hw": "slave"}
