"""Test helper of the secure-session tests: what a bag holds, read with rosbags (an independent reader)."""

from __future__ import annotations

from pathlib import Path


def bag_counts(bag: Path) -> tuple[dict[str, int], set[str]]:
    """Messages per topic in ``bag``, and the joint names of its ``/wing/command`` messages (empty when the
    bag was never closed)."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    names: set[str] = set()
    if not (bag / "metadata.yaml").is_file():
        return {}, names
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
        counts = {c.topic: 0 for c in r.connections}
        for c, _, raw in r.messages():
            counts[c.topic] += 1
            if c.topic == "/wing/command":
                names.update(r.deserialize(raw, c.msgtype).name)
    return counts, names
