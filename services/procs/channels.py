"""Where the fault-injection layer plugs into a receiver (see ``Inbox`` in runtime.py).

``channel_for(config, stream, receiver)`` returns ``None`` (a clean channel) unless the
configuration names impairments for that stream; :mod:`services.faults` provides them.
"""

from __future__ import annotations

from services.faults.channel import build_channel

__all__ = ["channel_for"]


def channel_for(config, stream: str, receiver: str):
    """The impairment channel of ``stream`` (``"master/pose"``) as seen by ``receiver``."""
    impairments = getattr(config, "impairments", None)
    if not impairments:
        return None
    return build_channel(config, stream, receiver)
