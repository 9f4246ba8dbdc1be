"""The names of a cell's services and the side each belongs to.

A leaf: it imports nothing, so the configuration (``run.cpu_affinity``), the fault models
(an impairment names the services it applies to) and the processes all read the same names
without importing each other (docs/architecture.md, "Layers").
"""

__all__ = ["EXTRA_SERVICES", "SERVICES", "SIDE_OF"]

#: The four services of the control loops.
SERVICES = ("master-hw", "master", "slave", "slave-hw")
#: Services that are not part of the control loops.
EXTRA_SERVICES = ("recorder",)
SIDE_OF = {
    "master-hw": "master", "master": "master", "slave": "slave", "slave-hw": "slave",
    "recorder": "system",
}
