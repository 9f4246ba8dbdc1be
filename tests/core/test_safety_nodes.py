"""What the controller nodes tell the safety machine: the master's motion since the slave
last heard it (``moved_*``), measured from where it was ``stale_ticks + 1`` ticks before it
left ENGAGED. Stand-in controllers; the closed loop is in the library's stall scenarios."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from services.nodes.master_control import MasterControlNode
from services.nodes.samples import PoseSample
from teleop_core.control.pose import PoseTwist
from teleop_core.safety.state_machine import SafetyConfig, SafetyMachine
from teleop_core.safety.states import SafetyState as S

IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])


class _Controller:
    """The master's mapped pose is q[:3] (metres); no torque."""

    def __init__(self) -> None:
        self.mapping = None
        self.model = SimpleNamespace(fk=lambda q: np.eye(4))

    def step(self, q, qd, peer, gain_scale=1.0, peer_energy_j=0.0, peer_wrench=None):
        own = PoseTwist(np.asarray(q[:3], dtype=float), IDENTITY, np.zeros(3), np.zeros(3))
        return SimpleNamespace(own=own, tau=np.zeros(6), passivity=None, error=None)


class _Spy(SafetyMachine):
    def __init__(self, config) -> None:
        super().__init__("master", config)
        self.moved: list[float] = []  # what the node told the machine in FADE

    def update(self, *args, **kwargs):
        if self.state == S.FADE:
            self.moved.append(kwargs.get("moved_m"))
        return super().update(*args, **kwargs)


def _run(path_m, outage=(200, 230), n: int = 300):
    """The master's x along ``path_m(k)``; the slave's poses stop during ``outage``."""
    config = SafetyConfig()
    node = MasterControlNode(_Controller(), _Spy(config))
    node._index = lambda q, peer: None  # no mapping to re-index in this stand-in
    last = None
    for k in range(n):
        if not outage[0] <= k < outage[1] or last is None:
            state = S.ENGAGED if k > 30 else S.INIT
            pose = PoseTwist(np.zeros(3), IDENTITY, np.zeros(3), np.zeros(3))
            last = PoseSample(k - 1, pose, np.zeros(6), state)
        out = node.step(k, np.array([path_m(k), 0.0, 0.0]), np.zeros(6), last)
        if out.decision.transition:
            node.changes = getattr(node, "changes", []) + [out.decision.transition]
    return node


def test_the_motion_counts_from_where_the_slave_last_heard_the_master():
    fade_at = 200 + SafetyConfig().stale_ticks  # the slave's last pose is of tick 199
    # 0.8 mm in the 10 ticks before the FADE, then still: within the 1 mm tolerance
    node = _run(lambda k: 0.0008 * min(max(k - (fade_at - 10), 0), 10) / 10)
    assert node.changes[-2:] == ["ENGAGED->FADE", "FADE->ENGAGED"], "kept"
    assert max(node.safety.moved) == 0.0008, "the motion before the FADE counts"
    # 1.5 mm just before the FADE: beyond the tolerance, re-indexed
    node = _run(lambda k: 0.0015 * min(max(k - (fade_at - 15), 0), 10) / 10)
    assert node.changes[-3:] == ["ENGAGED->FADE", "FADE->ALIGNING", "ALIGNING->ENGAGED"]
    assert node.safety.moved[0] == 0.0015, "measured from stale_ticks + 1 before the FADE"
    # the same 1.5 mm long before the outage is no motion during it
    node = _run(lambda k: 0.0015 * min(max(k - 100, 0), 10) / 10)
    assert node.changes[-2:] == ["ENGAGED->FADE", "FADE->ENGAGED"]
    assert max(node.safety.moved) == 0.0
