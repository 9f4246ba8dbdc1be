"""The transport adapter: the only code in the project that talks to Zenoh.

Public API::

    ZenohConfig, to_zenoh_config          # topology config -> zenoh.Config (config.py)
    KeySpace, StreamKey, build_key, parse_key, SIDES, STREAMS   # key expressions (keys.py)
    QosPreset, CONTROL, STATUS, TELEMETRY, DEFAULT, qos_for_stream   # QoS (qos.py)
    Transport, Publisher, Subscription    # the session owner (session.py)
    PolledSubscription                    # samples taken by the loop thread (polled.py)
    Mailbox, LatestMailbox, FifoMailbox   # receive side, never blocks Zenoh (mailbox.py)
    PresenceWatcher, service_name         # liveliness-based presence (presence.py)

See docs/transport.md.
"""

from services.transport.keys import SIDES, STREAMS, KeySpace, StreamKey, build_key, parse_key
from services.transport.mailbox import FifoMailbox, LatestMailbox, Mailbox
from services.transport.polled import PolledSubscription
from services.transport.presence import PresenceWatcher, service_name
from services.transport.qos import CONTROL, DEFAULT, STATUS, TELEMETRY, QosPreset, qos_for_stream
from services.transport.session import Publisher, Subscription, Transport
from teleop_config.transport import ZenohConfig, to_zenoh_config, validate_endpoint

__all__ = [
    "CONTROL",
    "DEFAULT",
    "SIDES",
    "STATUS",
    "STREAMS",
    "TELEMETRY",
    "FifoMailbox",
    "KeySpace",
    "LatestMailbox",
    "Mailbox",
    "PolledSubscription",
    "PresenceWatcher",
    "Publisher",
    "QosPreset",
    "StreamKey",
    "Subscription",
    "Transport",
    "ZenohConfig",
    "build_key",
    "parse_key",
    "qos_for_stream",
    "service_name",
    "to_zenoh_config",
    "validate_endpoint",
]
