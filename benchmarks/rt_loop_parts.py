"""CPU budget of one 1 kHz tick of each service loop, part by part, without Zenoh.

Replays the demo scenario (the reference loop's torques and peer poses) through fresh
nodes and the services' own per-tick code outside the transport: the hardware's
``read``/``apply`` (pybullet), building + encoding each message (``services.wire``),
decoding + filtering each received one (``teleop_core.messages.receive``, what the Zenoh
callback thread does), the node step, and the telemetry row (``TelemetryWriter.add``,
with its batch flush every 100 ticks; the batch is encoded but not sent). Each part is
timed with ``perf_counter_ns``; ``--paced`` sleeps 0.25 ms before each loop's body (four
bodies per simulated millisecond), so that every body starts after a sleep, as in the
services, instead of back-to-back.

    /work/venv/bin/python benchmarks/rt_loop_parts.py [--ticks 3000] [--paced]
"""

from __future__ import annotations

import argparse
import json
import time
from collections import defaultdict

import numpy as np

from services.config import load_config
from services.local import run_reference
from services.nodes import build
from services.telemetry import LOOP_FIELD, TelemetryWriter, phase_code
from services.wire import StreamPublisher, joint_state_msg, pose_msg, torque_msg
from teleop_core.messages import (
    JointState,
    PeerPose,
    RejectionCounters,
    StreamFilter,
    TorqueCommand,
    encode,
    receive,
)
from teleop_records.records import passivity_row


class _NoPub:
    def put(self, payload: bytes) -> None:
        pass


def _receiver(cls, sender: str):
    flt, counters = StreamFilter(expected_type=cls, expected_sender=sender), RejectionCounters()
    return lambda payload: receive(payload, flt, counters)


def measure(ticks: int, paced: bool) -> dict[str, dict[str, float]]:
    cfg = load_config(None, {"run.max_ticks": ticks})
    poses = {"master": [], "slave": []}
    ref = run_reference(cfg, on_tick=lambda k, m, s: (poses["master"].append(m.pose_out),
                                                      poses["slave"].append(s.pose_out)))
    a, cell = ref.records.arrays, cfg.cell
    arms = {"master-hw": build.build_master_arm(cfg), "slave-hw": build.build_slave_arm(cfg)}
    nodes = {"master": build.build_master_control(cfg), "slave": build.build_slave_control(cfg)}
    pubs = {f"{n}:{s}": StreamPublisher(_NoPub(), f"{cell}/{n}") for n, s in (
        ("master-hw", "js"), ("slave-hw", "js"), ("master", "tau"), ("master", "pose"),
        ("slave", "tau"), ("slave", "pose"))}
    telemetry = {n: TelemetryWriter(n, lambda b: None) for n in
                 ("master-hw", "master", "slave", "slave-hw")}
    rx = {"master-hw": _receiver(TorqueCommand, f"{cell}/master"),
          "slave-hw": _receiver(TorqueCommand, f"{cell}/slave"),
          "master:js": _receiver(JointState, f"{cell}/master-hw"),
          "slave:js": _receiver(JointState, f"{cell}/slave-hw"),
          "master:pose": _receiver(PeerPose, f"{cell}/slave"),
          "slave:pose": _receiver(PeerPose, f"{cell}/master")}
    ns: dict[str, dict[str, list[int]]] = defaultdict(lambda: defaultdict(list))
    clock = time.perf_counter_ns
    wire: dict[str, bytes] = {}

    class _Timer:
        """``with timer(service, part):`` adds the block's duration to that part."""

        def __call__(self, service: str, name: str):
            self.key = (service, name)
            return self

        def __enter__(self):
            self.t0 = clock()

        def __exit__(self, *exc):
            ns[self.key[0]][self.key[1]].append(clock() - self.t0)

    timer = _Timer()
    loop = {LOOP_FIELD: (1_000_000, 100_000)}  # the loop timing every row carries
    for k in range(ref.records.n):
        for hw, side in (("master-hw", "master"), ("slave-hw", "slave")):
            if paced:
                time.sleep(0.00025)
            arm, tel = arms[hw], telemetry[hw]
            with timer(hw, "read"):
                state = arm.read()
            with timer(hw, "joint_state build+encode"):
                wire[f"{side}:js"] = encode(joint_state_msg(pubs[f"{hw}:js"], state))
            if k > 0:
                with timer(hw, "torque decode+filter (callback)"):
                    rx[hw](wire[hw])
            with timer(hw, "apply (physics)"):
                arm.apply(a["tau_m" if side == "master" else "tau_s"][k])
            with timer(hw, "telemetry row"):
                if side == "master":
                    tel.add(k, q_m=state.q, qd_m=state.qd, hand_wrench_m=arm.arm.hand_wrench,
                            target_m=arm.target_m, grip=arm.grip,
                            phase_code=phase_code(arm.phase), **loop)
                else:
                    tel.add(k, q_s=state.q, qd_s=state.qd, wrench_s=state.wrench, **loop)
        for side, peer in (("master", "slave"), ("slave", "master")):
            if paced:
                time.sleep(0.00025)
            node, tel = nodes[side], telemetry[side]
            with timer(side, "joint_state decode+filter (callback)"):
                js = rx[f"{side}:js"](wire[f"{side}:js"])
            used = None
            if k > 0:
                with timer(side, "peer pose decode+filter (callback)"):
                    used = rx[f"{side}:pose"](wire[f"{peer}:pose"])
            sample = poses[peer][k - 1] if k > 0 else None
            with timer(side, "node step"):
                if side == "master":
                    out = node.step(k, js.q, js.qd, sample)
                else:
                    out = node.step(k, js.q, js.qd, js.wrench, sample)
            with timer(side, "torque build+encode"):
                wire[f"{side}-hw"] = encode(torque_msg(pubs[f"{side}:tau"], k, out.tau))
            with timer(side, "pose build+encode"):
                wire[f"{side}:pose"] = encode(pose_msg(pubs[f"{side}:pose"], out.pose_out, used))
            own, d = out.pose_out.pose, out.decision
            with timer(side, "telemetry row"):
                if side == "master":
                    tel.add(k, tau_m=out.tau, x_m=own.position_m, eps_m=own.eps,
                            state_m=int(d.state), gain_m=d.gain_scale, age_m=1,
                            passivity_m=passivity_row(out.control.passivity), **loop)
                else:
                    e = out.control.error.e if out.control.error is not None else np.zeros(6)
                    tel.add(k, tau_s=out.tau, x_s=own.position_m, eps_s=own.eps, e_s=e,
                            state_s=int(d.state), gain_s=d.gain_scale, age_s=1,
                            passivity_s=passivity_row(out.control.passivity), **loop)
    for arm in arms.values():
        arm.arm.close()
    nodes["slave"].dynamics.close()
    out: dict[str, dict[str, float]] = {}
    for service, parts in ns.items():
        row = {}
        for name, values in parts.items():
            v = np.asarray(values) / 1e3
            row[name] = {"median_us": float(np.median(v)), "mean_us": float(v.mean()),
                         "p99_us": float(np.percentile(v, 99))}
        row["TOTAL (sum of means)"] = {"mean_us": sum(r["mean_us"] for r in row.values())}
        out[service] = row
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=3000)
    parser.add_argument("--paced", action="store_true")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    res = measure(args.ticks, args.paced)
    if args.json:
        print(json.dumps(res, indent=2))
        return
    mode = "each body after a 0.25 ms sleep" if args.paced else "back-to-back"
    print(f"per-tick parts over {args.ticks} ticks ({mode}), µs:")
    for service, parts in res.items():
        print(f"  {service}")
        for name, r in parts.items():
            extra = (f"median {r['median_us']:7.1f}  p99 {r['p99_us']:7.1f}  "
                     if "median_us" in r else " " * 32)
            print(f"    {name:38s} {extra}mean {r['mean_us']:7.1f}")


if __name__ == "__main__":
    main()
