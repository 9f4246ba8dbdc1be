"""The one-process reference loop: all four nodes, tick by tick, deterministic.

Master hardware, master controller, slave controller and slave hardware run in one process
in lockstep; the two pose streams between the sites pass through delay lines of
``run.delay_ticks`` ≥ 1 ticks (no tick waits on itself). This is the ground truth that the
networked services reproduce exactly in ``--clock sim``.

Order of one tick k: both hardware states of tick k are read; each controller takes the
newest peer sample of tick ≤ k − d; both torques are applied for one control period. Poses
cross every ``run.pose_period_ticks`` ticks (:mod:`services.nodes.pose_schedule`). A pose
stream that ``impairments`` name crosses as the networked cell carries it — packed, through
the receiver's fault channel, decoded, filtered and counted (:mod:`services.pose_links`) —
so that a scenario of network impairments runs here as it runs in processes (``teleop
scenario run --in-process``); process faults and e-stop presses need the processes.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

from services.nodes import build
from services.nodes.pose_schedule import PoseSchedule
from services.nodes.samples import ControllerOutput
from services.pose_links import link_of
from sim_hw.motions import Motion
from teleop_records.records import Records, Transition, passivity_row
from teleop_wire import RejectionCounters

__all__ = ["ReferenceRun", "record_tick", "run_reference"]


@dataclass
class ReferenceRun:
    records: Records
    compute_ns: dict[str, list[int]]
    wall_s: float
    #: Each controller's rejection counters (of its impaired pose stream; else all zero).
    counters: dict[str, RejectionCounters] = field(default_factory=dict)


def record_tick(rec: Records, k: int, master_arm, slave_state, out_m, out_s) -> None:
    """Fill row ``k`` from the node outputs (shared with the networked recorder)."""
    a = rec.arrays
    sm = master_arm.last_state
    a["tick"][k] = k
    a["grip"][k] = master_arm.grip
    rec.phase[k] = master_arm.phase
    a["state_m"][k] = out_m.decision.state
    a["state_s"][k] = out_s.decision.state
    a["gain_m"][k] = out_m.decision.gain_scale
    a["gain_s"][k] = out_s.decision.gain_scale
    a["q_m"][k], a["qd_m"][k], a["tau_m"][k] = sm.q, sm.qd, out_m.tau
    a["q_s"][k], a["qd_s"][k], a["tau_s"][k] = slave_state.q, slave_state.qd, out_s.tau
    own_m, own_s = out_m.pose_out.pose, out_s.pose_out.pose
    a["x_m"][k], a["eps_m"][k] = own_m.position_m, own_m.eps
    a["x_s"][k], a["eps_s"][k] = own_s.position_m, own_s.eps
    if out_s.control.error is not None:
        a["e_s"][k] = out_s.control.error.e
    a["wrench_s"][k] = slave_state.wrench
    a["hand_wrench_m"][k] = master_arm.arm.hand_wrench
    a["target_m"][k] = master_arm.target_m
    a["passivity_m"][k] = passivity_row(out_m.control.passivity)
    a["passivity_s"][k] = passivity_row(out_s.control.passivity)
    for name, out in (("age_s", out_s), ("age_m", out_m)):
        echo = out.pose_out.echo_tick
        a[name][k] = -1 if echo < 0 else k - echo
    for side, out in (("master", out_m), ("slave", out_s)):
        if out.decision.transition:
            rec.transitions.append(Transition(k, side, out.decision.transition))


def run_reference(
    config,
    motion: Motion | None = None,
    on_tick: Callable[[int, ControllerOutput, ControllerOutput], None] | None = None,
) -> ReferenceRun:
    """Run the motion of ``config`` (or ``motion``) to the end; return its records."""
    motion = motion or build.motion_of(config)
    master_arm = build.build_master_arm(config, motion)
    slave_arm = build.build_slave_arm(config)
    master_ctl = build.build_master_control(config)
    slave_ctl = build.build_slave_control(config)
    period = master_arm.arm.control_period_s
    n = config.run.max_ticks or motion.ticks(period)
    rec = Records(n, master_arm.arm.dof, slave_arm.arm.dof)
    counters = {"master": RejectionCounters(), "slave": RejectionCounters()}
    to_slave = link_of(config, "master", "slave", counters["slave"])
    to_master = link_of(config, "slave", "master", counters["master"])
    schedule = PoseSchedule.of(config)
    compute = {"master": [], "slave": []}
    clock = time.perf_counter_ns
    t0 = time.perf_counter()
    for k in range(n):
        sm, ss = master_arm.read(), slave_arm.read()
        t = clock()
        out_m = master_ctl.step(k, sm.q, sm.qd, to_master.at(k), master_arm.clutch)
        t1 = clock()
        out_s = slave_ctl.step(k, ss.q, ss.qd, ss.wrench, to_slave.at(k))
        compute["master"].append(t1 - t)
        compute["slave"].append(clock() - t1)
        if schedule.due(k):
            to_slave.push(out_m.pose_out, to_master.used)
            to_master.push(out_s.pose_out, to_slave.used)
        master_arm.apply(out_m.tau)
        slave_arm.apply(out_s.tau)
        record_tick(rec, k, master_arm, ss, out_m, out_s)
        if on_tick is not None:
            on_tick(k, out_m, out_s)
    for node in (master_arm, slave_arm):
        node.arm.close()
    return ReferenceRun(rec, compute, time.perf_counter() - t0, counters)
