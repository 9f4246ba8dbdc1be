"""The controller services ``master`` and ``slave``: one node, one loop, paced by its hw.

Per tick k: take ``hw/joint_state`` of tick k from this site's hardware, take the peer's
pose — in lockstep exactly the newest one of tick ≤ k − d (the configured cross-site
delay), in realtime the newest received — run the node (safety machine, law, limits) and
publish ``hw/torque_cmd``, and this side's ``pose`` at the ticks the split-rate schedule
says (every ``run.pose_period_ticks``: :mod:`services.nodes.pose_schedule`).

In lockstep a controller waits for the peer pose of tick k − d while the peer is present;
when the peer's liveliness token is gone it stops waiting, the pose goes stale and the
safety machine moves to HOLD/FADE after ``safety.stale_ticks`` ticks, exactly as the
one-process reference would with the peer silent. In realtime the two sites' ticks share one
epoch (services/procs/site_clock.py), so the age of the peer pose is the tick due now minus
its tick, as in lockstep, and at least the time since it arrived (``site_clock.RealtimeAge``).
"""

from __future__ import annotations

import logging
import time

from services.nodes import build
from services.nodes.pose_schedule import PoseSchedule
from services.procs import required_services
from services.procs.peer_buffer import PeerBuffer
from services.procs.realtime import enter_realtime
from services.procs.runtime import ServiceRuntime
from services.procs.site_clock import RealtimeAge
from services.procs.timing import RESEND_S, LoopStats, StageCpu
from services.wire import pose_bytes, sample_of, torque_bytes
from teleop_records.records import passivity_row
from teleop_wire import JointState, JointStateFlags, PeerPose, SiteClock

__all__ = ["STAGES", "main"]

log = logging.getLogger(__name__)

#: The stages of a controller's tick whose thread CPU the loop's summary gives
#: (services.procs.timing.StageCpu): the wait for its joint state (the wake-up, the
#: joint state's receive; in lockstep also the wait itself), the peer pose's receive, the
#: node (safety machine, law, limits), the torque's encode + put, the pose's encode + put,
#: the telemetry row.
STAGES = ("wait", "peer", "node", "torque", "pose", "report")
WAIT, PEER, NODE, TORQUE, POSE, REPORT = range(len(STAGES))


class _Resender:
    """The last message of each of this loop's streams, re-sent while the loop waits."""

    def __init__(self) -> None:
        self._last: list = []
        self._next = 0.0

    def sent(self, *pairs) -> None:
        self._last = list(pairs)
        self._next = time.monotonic() + RESEND_S

    def maybe(self) -> None:
        if self._last and time.monotonic() > self._next:
            for pub, make in self._last:
                pub.put(make())
            self._next = time.monotonic() + RESEND_S


def _wait_joint_state(rt, inbox, tick, hw_name, lockstep: bool, resender: _Resender):
    """The joint state of ``tick`` (lockstep) or the newest one; ``None`` once this site's
    hardware is gone. A late (frozen) hardware is waited for, with a warning: without its
    state there is nothing to control, and its own watchdog keeps the arm safe."""
    warn_at = time.monotonic() + rt.config.run.lockstep_timeout_s
    mark = inbox.progress()
    while not rt.stop.is_set():
        if lockstep:
            resender.maybe()
            item = inbox.take()
        else:  # the wait and the take in one (Inbox.get): the loop is usually ahead
            item = inbox.get(0.05)
        if item is not None and (not lockstep or item[1].tick >= tick):
            return item[1]
        if item is None:
            if not rt.alive(hw_name):
                return None
            if time.monotonic() > warn_at:
                rt.lockstep_timeout(f"joint state of tick {tick} from {hw_name}", inbox, mark)
                warn_at = time.monotonic() + rt.config.run.lockstep_timeout_s
                mark = inbox.progress()
            if lockstep:
                inbox.wait(0.05)
    return None


def _wait_peer(rt, peers: PeerBuffer, tick: int, peer_name: str, resender: _Resender,
               period: int = 1):
    """Lockstep: wait until the peer pose of ``tick`` (a tick the peer sends at) is here,
    the peer is gone, or late; only while the peer is in step (its pose of the send tick
    before, ``tick − period``, came)."""
    peers.pull()
    if tick < 0 or peers.lagging or peers.newest_tick < tick - period:
        return
    deadline = time.monotonic() + rt.config.run.lockstep_timeout_s
    mark = peers.inbox.progress()
    while not rt.stop.is_set():
        resender.maybe()
        peers.pull()
        if peers.has(tick) or not rt.alive(peer_name):
            return
        if time.monotonic() > deadline:
            rt.lockstep_timeout(f"peer pose of tick {tick} from {peer_name}", peers.inbox, mark)
            peers.lagging = True
            return
        peers.inbox.wait(0.05)


def main(config, name: str) -> int:
    """Run one controller until its hardware stops or it is stopped."""
    master = name == "master"
    # The node first (its compiled kernel loads in ~1 s), so that once this service is
    # present a stop request is handled at once.
    node = build.build_master_control(config) if master else build.build_slave_control(config)
    rt = ServiceRuntime(config, name)
    rt.install_signal_handlers()
    peer_name = "slave" if master else "master"
    hw_name = f"{name}-hw"
    lockstep = config.run.clock == "sim"
    d = config.run.delay_ticks
    schedule = PoseSchedule.of(config)
    period_ns = round(1e9 / config.run.rate_hz)
    joint_inbox = rt.inbox(rt.side, "hw/joint_state", JointState, fifo=lockstep, sender=hw_name)
    peers = PeerBuffer(
        rt.inbox(peer_name, "pose", PeerPose, fifo=True, sender=peer_name), rt.counters,
        config.safety.stale_ticks + d if lockstep else None,
    )
    if not lockstep:
        clock = rt.inbox(rt.side, "clock", SiteClock, fifo=False, sender=hw_name)
        age_of = RealtimeAge(clock, period_ns)
    torque_pub = rt.publisher(rt.side, "hw/torque_cmd")
    pose_pub = rt.publisher(rt.side, "pose")
    stages = StageCpu(STAGES)
    mark = stages.mark
    stats = LoopStats(None if lockstep else period_ns, stages)
    hold = None if lockstep else enter_realtime(config.run, name, config.transport.site_link)
    rt.wait_for(required_services(config), config.run.startup_timeout_s)
    for pub in (torque_pub, pose_pub):
        pub.wait_matched(config.run.startup_timeout_s)
    tick = 0
    resender = _Resender()
    last_used = last_pose = sent_at = None

    def last_pose_pair(make):
        return () if make is None else ((pose_pub, make),)

    try:
        while not rt.stop.is_set():
            js = _wait_joint_state(rt, joint_inbox, tick, hw_name, lockstep, resender)
            if js is None:
                break
            mark(WAIT)
            stats.begin()
            tick = js.tick
            peers.now_tick = tick
            if lockstep:
                _wait_peer(rt, peers, schedule.newest_sent(tick - d), peer_name, resender,
                           schedule.period_ticks)
                item = peers.at(tick - d)
            else:
                peers.pull()
                item = peers.at(1 << 62)
            sample, used, echo_tick = None, None, None
            if item is not None:
                rx_ns, used, _ = item
                echo_tick = used.tick
                if not lockstep:
                    echo_tick = tick - age_of(tick, used.tick, rx_ns)
                sample = sample_of(used, tick=echo_tick)
            mark(PEER)
            if js.flags & JointStateFlags.ESTOP:  # the hardware's stop is latched
                node.safety.request_estop()
            else:
                node.safety.clear_estop()
            if master:
                out = node.step(tick, js.q, js.qd, sample,
                                bool(js.flags & JointStateFlags.CLUTCH))
            else:
                out = node.step(tick, js.q, js.qd, js.wrench, sample)
            mark(NODE)

            def make_torque(tick=tick, tau=out.tau, impedance=out.impedance):
                return torque_bytes(torque_pub, tick, tau, impedance=impedance)

            def make_pose(sample=out.pose_out, used=used):
                return pose_bytes(pose_pub, sample, used)

            torque_pub.put(make_torque())
            mark(TORQUE)
            if not lockstep and used is not None and used is not last_used:
                stats.latency(used.stamp_ns)  # once per pose: a held one is no new hop
            last_used = used
            if schedule.newest_sent(tick) != sent_at:  # realtime: also after a missed one
                pose_pub.put(make_pose())
                last_pose, sent_at = make_pose, schedule.newest_sent(tick)
            resender.sent((torque_pub, make_torque), *last_pose_pair(last_pose))
            stats.end()
            mark(POSE)
            # The age reported is the one the watchdog judged (site_clock.RealtimeAge).
            _report(rt, master, tick, out, echo_tick, stats.last())
            mark(REPORT)
            tick += 1
    finally:
        if hold is not None:
            hold.close()
        rt.close(rt.finals(loop=stats.summary()))
    return 0


def _report(rt: ServiceRuntime, master: bool, tick: int, out, used_tick, loop_ns) -> None:
    d, own = out.decision, out.pose_out.pose
    if d.transition:
        rt.telemetry.event(tick, rt.side, d.transition)
    age = -1 if used_tick is None else tick - used_tick
    pc = passivity_row(out.control.passivity)
    if master:
        rt.telemetry.add(tick, tau_m=out.tau, x_m=own.position_m, eps_m=own.eps,
                         state_m=int(d.state), gain_m=d.gain_scale, age_m=age,
                         passivity_m=pc, loop_ns=loop_ns)
        return
    e = out.control.error.e if out.control.error is not None else [0.0] * 6
    rt.telemetry.add(tick, tau_s=out.tau, x_s=own.position_m, eps_s=own.eps, e_s=e,
                     state_s=int(d.state), gain_s=d.gain_scale, age_s=age,
                     passivity_s=pc, loop_ns=loop_ns)
