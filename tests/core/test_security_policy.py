"""services.security policy model, default cell policy and the Zenoh access_control section."""

from __future__ import annotations

import json

import pytest
import zenoh
from pydantic import ValidationError

from services.security import (
    AccessPolicy,
    Grant,
    Subject,
    access_control_overrides,
    access_control_section,
    default_policy,
)
from services.security.policy import minimal_cover
from services.transport import ZenohConfig, to_zenoh_config


def _policy(*grants: Grant, names=("master", "slave")) -> AccessPolicy:
    subjects = {n: Subject(cert_common_names=[n]) for n in names}
    return AccessPolicy(subjects=subjects, grants=list(grants))


# --------------------------------------------------------------------------- validation


def test_grant_for_unknown_subject_is_an_error_naming_it() -> None:
    with pytest.raises(ValidationError, match=r"unknown subject 'intruder'") as info:
        _policy(Grant(subject="master", publish=["master/pose"]), Grant(subject="intruder"))
    assert "grants[1].subject" in str(info.value)


@pytest.mark.parametrize(
    "expr",
    ["", "/master/pose", "master/pose/", "master//pose", "mastr/pose", "teleop/cell0/master/pose",
     "master/**/**"],
)
def test_bad_key_expressions_are_rejected(expr: str) -> None:
    with pytest.raises(ValidationError, match="key expression"):
        Grant(subject="master", publish=[expr])


def test_key_expressions_are_canonical_and_may_start_with_a_wildcard() -> None:
    grant = Grant(subject="recorder", subscribe=["**", "*/presence/*", "system/**"])
    assert grant.subscribe == ["**", "*/presence/*", "system/**"]


@pytest.mark.parametrize(
    "subject",
    [{}, {"interfaces": ["lo"]}, {"link_protocols": ["tls"]}, {"cert_common_names": [" a"]}],
)
def test_subject_must_authenticate(subject: dict) -> None:
    with pytest.raises(ValidationError):
        Subject(**subject)


def test_one_certificate_name_for_two_subjects_is_an_error() -> None:
    with pytest.raises(ValidationError, match="'master' is claimed by subjects"):
        AccessPolicy(
            subjects={
                "master": Subject(cert_common_names=["master"]),
                "alias": Subject(cert_common_names=["master"]),
            }
        )


def test_unknown_fields_are_rejected() -> None:
    with pytest.raises(ValidationError, match="extra"):
        Grant(subject="master", put=["master/pose"])
    with pytest.raises(ValidationError, match="extra"):
        AccessPolicy(subjects={}, default_permission="allow")


# --------------------------------------------------------------------------- merging, allows


def test_minimal_cover_drops_duplicates_and_covered_expressions() -> None:
    cover = minimal_cover(["master/pose", "master/**", "master/pose", "slave/pose", "*/pose"])
    assert cover == ["*/pose", "master/**"]


def test_overlapping_and_duplicate_grants_are_merged() -> None:
    policy = _policy(
        Grant(subject="master", publish=["master/pose", "master/status"], watch_presence=False),
        Grant(subject="master", publish=["master/**", "master/pose"], watch_presence=False),
    )
    merged = policy.merged()
    assert merged["master"].publish == ("master/**",)
    assert merged["master"].watch_presence is False
    assert merged["slave"].publish == () and merged["slave"].watch_presence is False


def test_allows_requires_inclusion_not_overlap() -> None:
    policy = _policy(Grant(subject="master", publish=["master/pose"], subscribe=["system/**"]))
    assert policy.allows("master", "publish", "master/pose")
    assert not policy.allows("master", "publish", "master/*")  # wider than the grant
    assert not policy.allows("master", "subscribe", "master/pose")
    assert policy.allows("master", "subscribe", "system/clock")
    assert not policy.allows("slave", "publish", "master/pose")
    with pytest.raises(ValueError, match="unknown subject 'eve'"):
        policy.allows("eve", "publish", "master/pose")


def test_default_policy_matches_the_cell_roles() -> None:
    p = default_policy()
    for key in ["master/pose", "master/hw/torque_cmd", "master/status", "master/telemetry"]:
        assert p.allows("master", "publish", key) and not p.allows("slave", "publish", key)
    assert p.allows("master", "publish", "master/telemetry/loop")
    for key in ["slave/pose", "master/hw/joint_state", "system/clock"]:
        assert p.allows("master", "subscribe", key)
    assert p.allows("slave", "publish", "slave/hw/torque_cmd")
    assert p.allows("slave", "subscribe", "master/pose")
    assert p.allows("master-hw", "publish", "master/hw/joint_state")
    assert p.allows("master-hw", "subscribe", "master/hw/torque_cmd")
    assert not p.allows("master-hw", "publish", "master/hw/torque_cmd")
    assert p.allows("slave-hw", "subscribe", "slave/hw/torque_cmd")
    assert p.allows("slave-hw", "subscribe", "master/hw/joint_state")  # lockstep clock
    assert not p.allows("slave-hw", "subscribe", "master/hw/torque_cmd")
    assert not p.allows("slave-hw", "liveliness", "slave/presence/slave")
    assert p.allows("recorder", "subscribe", "**")
    assert not any(p.allows("recorder", "publish", k) for k in ["slave/pose", "system/status"])
    assert p.allows("recorder", "liveliness", "system/presence/recorder")
    assert not p.allows("recorder", "liveliness", "slave/presence/control")
    assert p.allows("master", "liveliness", "master/presence/control")
    assert not p.allows("master", "liveliness", "slave/presence/control")
    assert all(p.allows("router", a, "**") for a in ("publish", "subscribe", "liveliness"))


def test_default_policy_covers_the_keys_of_the_service_processes() -> None:
    """The naming of services/procs: presence <side>/presence/<name>, telemetry
    <side>/telemetry/<name>, the recorder reading */telemetry/*."""
    from teleop_config.names import EXTRA_SERVICES, SERVICES, SIDE_OF

    p = default_policy()
    for name in SERVICES + EXTRA_SERVICES:
        side = SIDE_OF[name]
        assert p.allows(name, "liveliness", f"{side}/presence/{name}"), name
        if name in SERVICES:
            assert p.allows(name, "publish", f"{side}/telemetry/{name}"), name
    assert p.allows("recorder", "subscribe", "*/telemetry/*")


def test_default_policy_subjects_follow_the_auth_mode() -> None:
    assert default_policy("cert").subjects["slave"].model_dump(exclude_defaults=True) == {
        "cert_common_names": ["slave"]
    }
    both = default_policy("both", interfaces=["lo"]).subjects["slave"]
    assert both.usernames == ["slave"] and both.cert_common_names == ["slave"]
    assert both.interfaces == ["lo"]
    extra = default_policy(extra_grants=[Grant(subject="operator", publish=["operator/**"])])
    assert extra.allows("operator", "publish", "operator/estop")


# --------------------------------------------------------------------------- zenoh section


def _rules_for(section: dict, subject: str) -> list[dict]:
    (policy,) = [p for p in section["policies"] if p["subjects"] == [subject]]
    by_id = {r["id"]: r for r in section["rules"]}
    return [by_id[i] for i in policy["rules"]]


def test_section_is_default_deny_and_accepted_by_zenoh() -> None:
    section = access_control_section(default_policy(), prefix="lab/teleop", cells=["c1", "c2"])
    assert section["enabled"] is True and section["default_permission"] == "deny"
    conf = zenoh.Config()
    conf.insert_json5("access_control", json.dumps(section))  # zenoh checks the schema
    assert json.loads(conf.get_json("access_control/default_permission")) == "deny"
    ids = [r["id"] for r in section["rules"]]
    assert len(ids) == len(set(ids))
    assert all(r["permission"] == "allow" for r in section["rules"])
    assert {s["id"] for s in section["subjects"]} == set(default_policy().subjects)


def test_section_rules_of_a_publisher_and_a_subscriber() -> None:
    section = access_control_section(default_policy(), prefix="p", cells=["c"])
    rules = _rules_for(section, "slave-hw")
    flows = {(m, r["flows"][0]): set(r["key_exprs"]) for r in rules for m in r["messages"]}
    assert flows[("put", "ingress")] == {
        "p/c/slave/hw/joint_state", "p/c/slave/telemetry/slave-hw", "p/c/slave/estop"
    }
    reads = {"p/c/slave/hw/torque_cmd", "p/c/master/hw/joint_state", "p/c/system/**",
             "p/c/operator/estop", "p/c/master/estop"}
    assert flows[("declare_subscriber", "ingress")] == reads
    assert flows[("put", "egress")] == reads
    assert flows[("declare_subscriber", "egress")] == {"p/c/**"}
    assert flows[("liveliness_token", "ingress")] == {"p/c/slave/presence/slave-hw"}
    assert flows[("declare_liveliness_subscriber", "ingress")] == {"p/c/*/presence/**"}


def test_section_for_many_cells_and_subject_without_grants() -> None:
    policy = AccessPolicy(
        subjects={"master": Subject(cert_common_names=["m"]), "idle": Subject(usernames=["i"])},
        grants=[Grant(subject="master", publish=["master/pose"])],
    )
    section = access_control_section(policy, prefix="t", cells=["a", "b"])
    (publish,) = [r for r in section["rules"] if r["id"] == "master/publish"]
    assert publish["key_exprs"] == ["t/a/master/pose", "t/b/master/pose"]
    assert [p["id"] for p in section["policies"]] == ["master"]  # idle: listed, no rule
    assert {"id": "idle", "usernames": ["i"]} in section["subjects"]
    with pytest.raises(ValueError, match="cell"):
        access_control_section(policy, cells=["a/b"])
    with pytest.raises(ValueError, match="cells"):
        access_control_section(policy, cells="cell0")


def test_overrides_plug_into_zenoh_config() -> None:
    cfg = ZenohConfig(mode="router", json5_overrides=access_control_overrides(default_policy()))
    conf = to_zenoh_config(cfg)
    assert json.loads(conf.get_json("access_control/enabled")) is True
