"""Configurations for the config tests: one with every optional field and every kind of
impairment (:data:`FULL`), and how to set one field of it to a given value."""

from __future__ import annotations

import copy

__all__ = ["FULL", "nested", "with_value"]

#: A config with every optional field set and one impairment of every kind, so that the
#: walk below meets every numeric field there is.
FULL = {
    "control.gains.master": {"stiffness_n_per_m": [500.0] * 3, "stiffness_nm": [50.0] * 3,
                             "damping_n_s_per_m": [10.0] * 3, "damping_nm_s": [0.75] * 3},
    "control.gains.allow_unstable_gains": True,  # the gains are bounded one by one below
    "control.elbow_target_m": [0.1, 0.2, 0.3],
    "control.zones.zones": [
        {"kind": "half_space", "point_m": [0, 0, 0], "normal": [0, 0, 1]},
        {"kind": "box", "center_m": [0.5, 0, 0.1], "half_extents_m": [0.1, 0.1, 0.1],
         "rotation_rpy_deg": [0, 0, 30]},
        {"kind": "sphere", "center_m": [0.5, 0, 0.1], "radius_m": 0.1}],
    "master_site.friction.actuator_deadband_nm": [1.0] * 6,
    "master_site.friction.static_nm": [1.0] * 6,
    "slave_site.ft_sensor.lowpass_cutoff_hz": 100.0,
    "run.max_ticks": 1000, "run.cpu_affinity": {"master": [0]},
    "recorder.recording_id": "abc", "recorder.sinks.rrd_path": "x.rrd",
    "recorder.cells": ["cell0", "cell1"],
    "impairments": [
        {"kind": "delay", "stream": "master/pose", "delay_ticks": 3, "start_tick": 1,
         "end_tick": 9},
        {"kind": "delay", "stream": "master/pose", "delay_ms": 3.0, "start_s": 0.1, "end_s": 0.2},
        {"kind": "jitter", "stream": "master/pose", "mean_ticks": 3, "spread_ticks": 1},
        {"kind": "jitter", "stream": "master/pose", "mean_ms": 3, "spread_ms": 1},
        {"kind": "loss", "stream": "master/pose", "probability": 0.1, "receivers": ["slave"]},
        {"kind": "burst_loss", "stream": "master/pose", "p": 0.1, "r": 0.5},
        {"kind": "duplicate", "stream": "master/pose", "probability": 0.1, "copies": 2},
        {"kind": "reorder", "stream": "master/pose", "probability": 0.1, "by_ticks": 2},
        {"kind": "reorder", "stream": "master/pose", "probability": 0.1, "by_ms": 2.0},
        {"kind": "corrupt", "stream": "master/pose", "probability": 0.1, "bits": 2},
        {"kind": "blackout", "stream": "master/pose", "start_tick": 5, "end_tick": 9},
        {"kind": "stall", "stream": "master/pose", "start_tick": 5, "end_tick": 9},
        {"kind": "rate_limit", "stream": "master/pose", "max_messages_per_s": 100,
         "max_bytes_per_s": 1e5, "burst_messages": 3},
        {"kind": "kill", "service": "master", "at_tick": 5},
        {"kind": "freeze", "service": "slave", "at_s": 0.5, "duration_s": 1.0},
        {"kind": "restart", "service": "slave-hw", "at_tick": 5, "down_ticks": 100},
        {"kind": "estop", "name": "stop", "start_tick": 50, "end_tick": 80},
    ],
}


def nested(overrides: dict) -> dict:
    """Dotted keys expanded into one nested document."""
    doc: dict = {}
    for dotted, item in copy.deepcopy(overrides).items():
        node = doc
        *head, last = dotted.split(".")
        for key in head:
            node = node.setdefault(key, {})
        node[last] = item
    return doc


def with_value(overrides: dict, path: str, value) -> dict:
    """``overrides`` (dotted keys) expanded into one document with ``path`` set to ``value``."""
    doc = nested(overrides)
    node = doc
    *head, last = path.split(".")
    for key in head:
        node = node[int(key)] if isinstance(node, list) else node.setdefault(key, {})
    if isinstance(node, list):
        node[int(last)] = value
    else:
        node[last] = value
    return doc
