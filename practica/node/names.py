"""ROS 2 name rules: validation and resolution of relative names against a namespace."""

from __future__ import annotations

import re

_TOKEN = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


class InvalidNameError(ValueError):
    """A node, namespace or topic name that ROS would refuse."""


def validate_node_name(name: str) -> str:
    if not isinstance(name, str) or not _TOKEN.match(name):
        raise InvalidNameError(
            f"invalid node name {name!r}: use letters, digits and underscores, not starting with a digit"
        )
    return name


def normalize_namespace(namespace: str | None) -> str:
    ns = (namespace or "/").strip()
    if not ns.startswith("/"):
        ns = "/" + ns
    if len(ns) > 1:
        ns = ns.rstrip("/")
        for token in ns[1:].split("/"):
            if not _TOKEN.match(token):
                raise InvalidNameError(f"invalid namespace {namespace!r}")
    return ns


def resolve_topic_name(topic: str, namespace: str = "/", node_name: str | None = None) -> str:
    """``cmd_vel`` in ``/r1`` -> ``/r1/cmd_vel``; ``/cmd_vel`` stays; ``~/x`` -> ``/ns/node/x``."""
    if not isinstance(topic, str) or not topic:
        raise InvalidNameError(f"invalid topic name {topic!r}")
    ns = normalize_namespace(namespace)
    if topic.startswith("~"):
        if node_name is None:
            raise InvalidNameError(f"private topic {topic!r} needs a node name")
        base = ns.rstrip("/") + "/" + node_name
        topic = base + topic[1:] if topic[1:].startswith("/") or topic == "~" else base + "/" + topic[1:]
    elif not topic.startswith("/"):
        topic = ns.rstrip("/") + "/" + topic
    topic = topic.rstrip("/") or "/"
    for token in topic[1:].split("/"):
        if not _TOKEN.match(token):
            raise InvalidNameError(
                f"invalid topic name {topic!r}: each part must be letters, digits and underscores"
            )
    return topic


def fully_qualified(name: str, namespace: str) -> str:
    ns = normalize_namespace(namespace)
    return ("" if ns == "/" else ns) + "/" + name
