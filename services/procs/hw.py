"""The hardware services ``master-hw`` and ``slave-hw``: one arm, one loop.

Per tick k: publish ``hw/joint_state`` (the state after k control periods), get the torque
command of tick k, apply it for one period, report the row to telemetry (in realtime the
same steps in the order apply, read, publish: see ``_run_realtime``).

* ``--clock sim`` (lockstep): the hardware is the clock of its site. It waits for the
  command of exactly tick k; only when its controller's presence is gone (or nothing comes
  within ``run.lockstep_timeout_s``) does it apply its safe command instead.
* ``--clock realtime``: the loop runs on the wall clock at ``run.rate_hz``, its ticks on the
  epoch both sites agreed (:mod:`services.procs.site_clock`); it applies the newest
  command, and the hardware watchdog applies the safe command when the newest is older
  than ``run.hw_watchdog_ticks`` periods.

Safe command: zero torque on the (counterbalanced) master; on the slave a joint hold with
gravity compensation is not available to the hardware, so it brakes (holds position) —
what a real arm's brakes do. The emergency stop (:mod:`services.procs.estop`) applies it too,
latched, whatever commands arrive.
"""

from __future__ import annotations

import logging
import time

import numpy as np

from services.nodes import build
from services.procs import required_services
from services.procs.estop import HardwareEStop
from services.procs.realtime import enter_realtime
from services.procs.runtime import ServiceRuntime
from services.procs.site_clock import SiteClockSync, first_tick
from services.procs.timing import RESEND_S, LoopStats, Pacer, StageCpu
from services.telemetry import phase_code
from services.wire import joint_state_bytes
from teleop_kernels.held import held_torque
from teleop_kernels.held import warm_up as held_warm_up
from teleop_wire import JointState, TorqueCommand, TorqueMode

__all__ = ["STAGES", "main"]

log = logging.getLogger(__name__)

#: The stages of a realtime hardware tick whose thread CPU the loop's summary gives
#: (services.procs.timing.StageCpu): the sleep to the deadline (its wake-up), the command's
#: receive, the e-stop's poll and report, the torque to apply (held or direct), the physics
#: step with it, the read of the new state, its encode + put (and the site clock's), the
#: telemetry row.
STAGES = ("sleep", "receive", "estop", "command", "physics", "read", "publish", "report")
SLEEP, RECEIVE, ESTOP, COMMAND, PHYSICS, READ, PUBLISH, REPORT = range(len(STAGES))


class _Arm:
    """The node of this site and how to report one row of it."""

    def __init__(self, cfg, name: str) -> None:
        self.master = name == "master-hw"
        self.node = build.build_master_arm(cfg) if self.master else build.build_slave_arm(cfg)
        motion = build.motion_of(cfg)
        period = self.node.arm.control_period_s
        self.n = cfg.run.max_ticks or motion.ticks(period)
        held_warm_up(self.node.arm.dof)

    def row(self, rt: ServiceRuntime, tick: int, state, loop_ns) -> None:
        if self.master:
            node = self.node
            rt.telemetry.add(tick, q_m=state.q, qd_m=state.qd, hand_wrench_m=node.arm.hand_wrench,
                             target_m=node.target_m, grip=node.grip,
                             phase_code=phase_code(node.phase), loop_ns=loop_ns)
        else:
            rt.telemetry.add(tick, q_s=state.q, qd_s=state.qd, wrench_s=state.wrench,
                             loop_ns=loop_ns)

    def safe(self, state) -> np.ndarray:
        """The torque this arm applies without a (fresh) command."""
        if self.master:
            return np.zeros(self.node.arm.dof)
        self.node.arm.brake(state.q)
        return np.zeros(self.node.arm.dof)


def _command(msg: TorqueCommand | None, arm: _Arm, state, latched: bool = False) -> np.ndarray:
    """The torque to apply now: the safe command unless a (fresh) TORQUE or IMPEDANCE
    command is there; an IMPEDANCE command's torque is held with the law's linearisation
    against this tick's state (exactly its torque when the state is the one it answers)."""
    if latched or msg is None or msg.mode not in _APPLIED:
        return arm.safe(state)
    if not arm.master:
        arm.node.arm.release_brake()
    if msg.mode == TorqueMode.IMPEDANCE:  # JointImpedance.torque, compiled
        return held_torque(msg.tau, msg.impedance, state.q, state.qd)
    return msg.tau


_APPLIED = (TorqueMode.TORQUE, TorqueMode.IMPEDANCE)


def _lockstep_command(rt: ServiceRuntime, inbox, tick: int, controller: str, resend, estop):
    deadline = time.monotonic() + rt.config.run.lockstep_timeout_s
    next_resend = time.monotonic() + RESEND_S
    mark = inbox.progress()
    while not rt.stop.is_set():
        estop.poll()  # a frozen controller must not keep a press from latching
        if time.monotonic() > next_resend:
            resend()
            next_resend = time.monotonic() + RESEND_S
        item = inbox.take()
        if item is not None:
            msg = item[1]
            if msg.tick == tick:
                return msg
            continue  # an older tick's command (after a timeout): skip it
        if not rt.alive(controller):
            return None
        if time.monotonic() > deadline:
            rt.lockstep_timeout(f"torque command of tick {tick} from {controller}", inbox, mark)
            return None
        inbox.wait(0.05)
    return None


class _OtherSite:
    """Lockstep: the other site's hardware joint states are its clock; ``wait(tick)`` keeps
    the two sites within one tick of each other, also while a controller is missing."""

    def __init__(self, rt: ServiceRuntime, other_side: str) -> None:
        self.rt = rt
        self.hw = f"{other_side}-hw"
        self.inbox = rt.inbox(other_side, "hw/joint_state", JointState, fifo=True,
                              sender=self.hw)
        self.tick = -1
        self._speeds: dict[int, float] = {}  # the other arm's largest |q̇| by tick, recent

    def speed_at(self, tick: int) -> float | None:
        """The other arm's largest |q̇| at ``tick`` (None if its state never came)."""
        return self._speeds.get(tick)

    def _take(self) -> None:
        for _, msg, _ in self.inbox.drain():
            self.tick = max(self.tick, msg.tick)
            self._speeds[msg.tick] = float(np.max(np.abs(msg.qd)))
        if len(self._speeds) > 64:
            for old in sorted(self._speeds)[:-8]:
                del self._speeds[old]

    def wait(self, tick: int, resend=None, estop=None) -> None:
        """Until the other site's hardware is at ``tick - 1`` (or gone, or the lockstep
        timeout). ``resend`` (this loop's last message) goes out every ``RESEND_S`` meanwhile:
        both hardware loops may wait here for each other, and a stream silent for longer
        than the filter's continuity bound (0.5 s of stamps) is only taken back after its
        5th message, so without re-sends both would wait out the whole timeout."""
        rt = self.rt
        deadline = time.monotonic() + rt.config.run.lockstep_timeout_s
        next_resend = time.monotonic() + RESEND_S
        mark = self.inbox.progress()
        while not rt.stop.is_set():
            if estop is not None:
                estop.poll()  # a press must latch while the other site stands still
            if resend is not None and time.monotonic() > next_resend:
                resend()
                next_resend = time.monotonic() + RESEND_S
            self._take()
            if self.tick >= tick - 1 or not rt.alive(self.hw):
                return
            if time.monotonic() > deadline:
                rt.lockstep_timeout(f"joint state of tick {tick - 1} from {self.hw}",
                                    self.inbox, mark)
                return
            self.inbox.wait(0.05)


def _run_lockstep(rt: ServiceRuntime, arm: _Arm, joint_pub, inbox, stats, controller,
                  other, estop) -> None:
    """Tick k: publish the state of tick k, wait for the command of tick k, apply it."""
    resend = None
    for tick in range(arm.n):
        if rt.stop.is_set():
            break
        other.wait(tick, resend, estop)
        stats.begin()
        state = arm.node.read()
        clutch = arm.node.clutch
        latched = estop.tick(tick, state.qd)
        joint_pub.put(joint_state_bytes(joint_pub, state, clutch, estop=latched))

        def resend(state=state, clutch=clutch, latched=latched):
            joint_pub.put(joint_state_bytes(joint_pub, state, clutch, estop=latched))

        msg = _lockstep_command(rt, inbox, tick, controller, resend, estop)
        arm.node.apply(_command(msg, arm, state, latched))
        stats.end()
        arm.row(rt, tick, state, stats.last())


def _run_realtime(rt: ServiceRuntime, arm: _Arm, joint_pub, inbox, stats, clock,
                  estop) -> dict:
    """At each deadline: apply the newest command, step, read, and publish the state last.

    The state goes out as the loop goes to sleep, so that Zenoh's thread sends it at once
    and the controller has the rest of the period to answer: the command applied at the
    next deadline is then the answer to this state (no tick of extra delay). Ticks are
    those of the sites' shared epoch (:mod:`services.procs.site_clock`); returns where this
    loop started on that timeline and the ticks it skipped.
    """
    period_ns = clock.period_ns
    watchdog = rt.config.run.hw_watchdog_ticks
    assert stats.stages is not None, "a realtime hardware loop marks its stages"
    mark = stats.stages.mark
    last_cmd_tick, latest = -(10**9), None
    # First: its gc.collect() takes a while.
    hold = enter_realtime(rt.config.run, rt.name, rt.config.transport.site_link)
    try:
        epoch = clock.agree(rt.config.run.startup_timeout_s)
        first = first_tick(epoch, time.time_ns(), period_ns)
        pacer = Pacer(period_ns, clock.to_monotonic_ns(epoch), first)
        state = arm.node.read()
        latched = estop.tick(first, state.qd)
        joint_pub.put(joint_state_bytes(joint_pub, state, arm.node.clutch, tick=first,
                                      estop=latched))
        while not rt.stop.is_set():
            tick = pacer.wait()
            if tick >= arm.n:
                break
            mark(SLEEP)
            stats.begin()
            item = inbox.take()
            if item is not None:
                last_cmd_tick, latest = tick, item[1]
            msg = latest if tick - last_cmd_tick <= watchdog else None
            mark(RECEIVE)
            latched = estop.tick(tick, state.qd)
            mark(ESTOP)
            command = _command(msg, arm, state, latched)
            mark(COMMAND)
            arm.node.apply(command)
            mark(PHYSICS)
            applied, state = state, arm.node.read()
            mark(READ)
            if tick + 1 < arm.n:  # the state after the last tick has no tick to answer in
                joint_pub.put(joint_state_bytes(joint_pub, state, arm.node.clutch, tick=tick + 1,
                                              estop=latched))
            clock.announce(tick)
            stats.end()
            mark(PUBLISH)
            arm.row(rt, tick, applied, stats.last())
            mark(REPORT)
    finally:
        hold.close()
    return {"epoch_unix_ns": epoch, "first_tick": first, "skipped_ticks": pacer.skipped,
            "clock_startup_hz": clock.startup_rate_hz}


def main(config, name: str) -> int:
    """Run one hardware service until its motion ends or it is stopped."""
    arm = _Arm(config, name)  # first: the master site's kernel loads in ~1 s
    rt = ServiceRuntime(config, name)
    rt.install_signal_handlers()
    controller = rt.side  # "master" or "slave": the controller of this site
    lockstep = config.run.clock == "sim"
    joint_pub = rt.publisher(rt.side, "hw/joint_state", zenoh_too=lockstep)  # (_OtherSite)
    inbox = rt.inbox(rt.side, "hw/torque_cmd", TorqueCommand, fifo=lockstep, sender=controller)
    period_ns = round(1e9 / config.run.rate_hz)
    stats = LoopStats(None if lockstep else period_ns, None if lockstep else StageCpu(STAGES))
    clock = None if lockstep else SiteClockSync(rt, period_ns)
    other = _OtherSite(rt, "slave" if rt.side == "master" else "master") if lockstep else None
    estop = HardwareEStop(rt, config.impairments, other.speed_at if lockstep else None)
    timeline: dict = {}
    rt.wait_for([controller], config.run.startup_timeout_s)
    rt.wait_for(required_services(config), config.run.startup_timeout_s)
    joint_pub.wait_matched(config.run.startup_timeout_s)
    try:
        if lockstep:
            _run_lockstep(rt, arm, joint_pub, inbox, stats, controller, other, estop)
        else:
            timeline = _run_realtime(rt, arm, joint_pub, inbox, stats, clock, estop)
    finally:
        estop.close()
        rt.close(rt.finals(loop={**stats.summary(), **timeline}, estop=estop.finals()))
        arm.node.arm.close()
    return 0
