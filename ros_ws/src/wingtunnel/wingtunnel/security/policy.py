"""Who may publish and subscribe what: the DDS Security permissions of each session enclave, from the topic
table (:mod:`wingtunnel.msgs.topics`), and the governance every enclave shares.

Enclaves are ``/wingtunnel/<name>`` for the session's processes: ``plant_sim``, ``controller``, ``stopper``
(the nodes: publish what the topic table says they publish, subscribe what :data:`~wingtunnel.msgs.topics.
SUBSCRIBES` says), ``recorder`` and ``live`` (the bag recorder and the Foxglove bridge: subscribe to every
session topic, publish none) and ``operator`` (``wingtunnel stopper deploy|reset`` and parameter reads:
requests only). Only ``controller`` publishes ``/wing/command``; only ``stopper`` publishes
``/stopper/command`` and ``/tunnel/speed_request``; only ``plant_sim`` the sensor, state and tunnel topics.

DDS names follow ROS 2's mangling (``rt`` + topic; services ``rq``/``rr`` + name + ``Request``/``Reply``),
as SROS2's permission templates produce them; laser topics are one wildcard, ``rt/wing/laser/*``, so the
permissions do not depend on the model's sensors. Every enclave also gets what any ROS 2 node needs:
``ros_discovery_info``, ``rt/rosout``, ``rt/parameter_events`` and the parameter services of its own node.
The documents allow domain ids 0..230 (the most Cyclone DDS accepts in them): sessions choose a free
domain at start.
"""

from __future__ import annotations

import datetime
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

from wingtunnel.errors import ConfigError
from wingtunnel.msgs import topics as tp

__all__ = ["ENCLAVES", "Grant", "enclave_grant", "governance_xml", "permissions_xml", "sros2_policy_xml"]

_SCHEMA = "http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_{}.xsd"
_LASERS = "rt" + tp.LASER_PATTERN.split("{", 1)[0] + "*"

ENCLAVES: dict[str, str] = {
    "/wingtunnel/plant_sim": "plant_sim",
    "/wingtunnel/controller": "controller",
    "/wingtunnel/stopper": "stopper",
    "/wingtunnel/recorder": "bag_recorder",
    "/wingtunnel/live": "foxglove_bridge",
    "/wingtunnel/operator": "wingtunnel_operator",
}
"""Enclave -> the ROS node name its process uses (for the node's own parameter services)."""

_ROLE = {"/wingtunnel/plant_sim": "plant_sim", "/wingtunnel/controller": "controller",
         "/wingtunnel/stopper": "stopper", "/wingtunnel/recorder": "recorder", "/wingtunnel/live": "recorder"}


@dataclass
class Grant:
    """DDS topics one enclave may publish and subscribe to (sorted, no duplicates)."""

    enclave: str
    publish: list[str] = field(default_factory=list)
    subscribe: list[str] = field(default_factory=list)


def _dds(topic: str) -> str:
    return _LASERS if topic == tp.LASER_PATTERN or topic.startswith(_LASERS[2:-1]) else "rt" + topic


def enclave_grant(enclave: str) -> Grant:
    """The permissions of ``enclave`` (one of :data:`ENCLAVES`; else a one-line ``ConfigError``)."""
    if enclave not in ENCLAVES:
        raise ConfigError(f"enclave {enclave!r}: expected one of {', '.join(ENCLAVES)}")
    node = ENCLAVES[enclave]
    role = _ROLE.get(enclave)
    pub: set[str] = {"ros_discovery_info", "rt/rosout", "rt/parameter_events",
                     f"rr/{node}/*Reply"}
    sub: set[str] = {"ros_discovery_info", "rt/parameter_events", f"rq/{node}/*Request"}
    if role in ("plant_sim", "controller", "stopper"):
        for spec in tp.TOPICS.values():
            if spec.publisher in (role, "*"):
                pub.add(_dds(spec.name))
        for item in tp.SUBSCRIBES[role]:
            sub.add(_LASERS if item in ("lasers", "monitored_lasers") else _dds(item))
        sub.add("rt/clock")  # sessions on simulated time
    elif role == "recorder":
        sub.update(_dds(spec.name) for spec in tp.TOPICS.values())
    if role == "stopper":
        for name, svc in tp.SERVICES.items():
            if svc.server == "stopper":
                sub.add(f"rq{name}Request")
                pub.add(f"rr{name}Reply")
    if enclave == "/wingtunnel/operator":
        for name in tp.SERVICES:
            pub.add(f"rq{name}Request")
            sub.add(f"rr{name}Reply")
        for srv in ("get_parameters", "list_parameters", "describe_parameters", "get_parameter_types"):
            pub.add(f"rq/*/{srv}Request")
            sub.add(f"rr/*/{srv}Reply")
    return Grant(enclave, sorted(pub), sorted(sub))


def _domains(parent: ET.Element) -> None:
    rng = ET.SubElement(ET.SubElement(parent, "domains"), "id_range")
    ET.SubElement(rng, "min").text = "0"
    ET.SubElement(rng, "max").text = "230"  # Cyclone DDS accepts domain ids up to 230 in these documents


def _document(kind: str) -> ET.Element:
    return ET.Element("dds", {"xmlns:xsi": "http://www.w3.org/2001/XMLSchema-instance",
                              "xsi:noNamespaceSchemaLocation": _SCHEMA.format(kind)})


def _text(root: ET.Element) -> bytes:
    ET.indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8") + b"\n"


def governance_xml() -> bytes:
    """The governance document: authenticated participants only, join access control, discovery and
    liveliness encrypted, every topic with read and write access control and its data encrypted (AES-GCM:
    confidential and authenticated). Unlike SROS2's default, RTPS messages are not signed and submessage
    metadata is not encrypted: on this 2-vCPU machine those per-packet operations made a secure session's
    recorder lose 4 % of the bag; without them it recorded everything (docs/security.md)."""
    root = _document("governance")
    rule = ET.SubElement(ET.SubElement(root, "domain_access_rules"), "domain_rule")
    _domains(rule)
    for tag, value in (("allow_unauthenticated_participants", "false"),
                       ("enable_join_access_control", "true"),
                       ("discovery_protection_kind", "ENCRYPT"), ("liveliness_protection_kind", "ENCRYPT"),
                       ("rtps_protection_kind", "NONE")):
        ET.SubElement(rule, tag).text = value
    topic = ET.SubElement(ET.SubElement(rule, "topic_access_rules"), "topic_rule")
    for tag, value in (("topic_expression", "*"), ("enable_discovery_protection", "true"),
                       ("enable_liveliness_protection", "true"), ("enable_read_access_control", "true"),
                       ("enable_write_access_control", "true"), ("metadata_protection_kind", "NONE"),
                       ("data_protection_kind", "ENCRYPT")):
        ET.SubElement(topic, tag).text = value
    return _text(root)


def permissions_xml(grant: Grant, not_before: datetime.datetime, not_after: datetime.datetime) -> bytes:
    """The permissions document of one enclave: its grant (subject ``CN=<enclave>``, the certificate's
    validity), allow rules for its topics, everything else denied."""
    root = _document("permissions")
    g = ET.SubElement(ET.SubElement(root, "permissions"), "grant", {"name": grant.enclave})
    ET.SubElement(g, "subject_name").text = f"CN={grant.enclave}"
    validity = ET.SubElement(g, "validity")
    ET.SubElement(validity, "not_before").text = not_before.strftime("%Y-%m-%dT%H:%M:%S")
    ET.SubElement(validity, "not_after").text = not_after.strftime("%Y-%m-%dT%H:%M:%S")
    allow = ET.SubElement(g, "allow_rule")
    _domains(allow)
    for tag, names in (("publish", grant.publish), ("subscribe", grant.subscribe)):
        topics = ET.SubElement(ET.SubElement(allow, tag), "topics")
        for name in names:
            ET.SubElement(topics, "topic").text = name
    ET.SubElement(g, "default").text = "DENY"
    return _text(root)


def sros2_policy_xml(enclaves: list[str] | None = None) -> bytes:
    """The same grants as an SROS2 policy document (format 0.2.0), for ``ros2 security generate_artifacts
    -k KEYSTORE -p FILE``: a keystore made by ROS 2's own tools with the topic table's permissions.

    Each enclave is one profile (``ns="/"``, its node name) with absolute names: ``rt/x`` becomes topic
    ``/x``; a service the enclave serves (it subscribes ``rq<name>Request`` and publishes
    ``rr<name>Reply``) is ``reply``; one it calls is ``request``. ``ros_discovery_info`` is not in the
    document: SROS2 adds it for rmw_cyclonedds_cpp."""
    root = ET.Element("policy", {"version": "0.2.0"})
    ens = ET.SubElement(root, "enclaves")
    for enclave in enclaves or list(ENCLAVES):
        grant = enclave_grant(enclave)
        pub, sub = set(grant.publish) - {"ros_discovery_info"}, set(grant.subscribe) - {"ros_discovery_info"}
        reply = sorted(n[2:-5] for n in pub if n.startswith("rr") and n.endswith("Reply")
                       and f"rq{n[2:-5]}Request" in sub)
        request = sorted(n[2:-7] for n in pub if n.startswith("rq") and n.endswith("Request")
                         and f"rr{n[2:-7]}Reply" in sub)
        pub -= {f"rr{n}Reply" for n in reply} | {f"rq{n}Request" for n in request}
        sub -= {f"rq{n}Request" for n in reply} | {f"rr{n}Reply" for n in request}
        if any(not n.startswith("rt/") for n in pub | sub):  # a grant this format cannot say: a bug here
            raise ValueError(f"{enclave}: not expressible as an SROS2 policy: "
                             f"{sorted(n for n in pub | sub if not n.startswith('rt/'))}")
        profile = ET.SubElement(
            ET.SubElement(ET.SubElement(ens, "enclave", {"path": enclave}), "profiles"), "profile",
            {"ns": "/", "node": ENCLAVES[enclave]})
        for kind, attr, names in (("topics", "publish", sorted(n[2:] for n in pub)),
                                  ("topics", "subscribe", sorted(n[2:] for n in sub)),
                                  ("services", "reply", reply), ("services", "request", request)):
            if names:
                block = ET.SubElement(profile, kind, {attr: "ALLOW"})
                for name in names:
                    ET.SubElement(block, kind[:-1]).text = name
    return _text(root)
