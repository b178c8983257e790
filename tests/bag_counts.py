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


def stamp_gaps(bag: Path, topic: str) -> dict[str, object]:
    """Where ``topic``'s header stamps in ``bag`` skip a sample: the first and last stamps [ns], how many
    steps are longer than 1.5 median steps and the last ten of them (index, step [ns]): what an assertion on
    a lost sample reports."""
    import numpy as np
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
        conns = [c for c in r.connections if c.topic == topic]
        st = np.sort(np.array([(m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec)
                               for m in (r.deserialize(raw, c.msgtype) for c, _, raw in r.messages(conns))],
                              dtype=np.int64))
    if st.size < 3:
        return {"n": int(st.size)}
    d = np.diff(st)
    gaps = np.nonzero(d > 1.5 * np.median(d))[0]
    # the plant's hold at t = 0 (before the first command) publishes on its own, slower cadence: its steps
    # are gaps too, at the start; the last ten say whether one was in the run
    return {"n": int(st.size), "first_ns": int(st[0]), "last_ns": int(st[-1]), "n_gaps": int(gaps.size),
            "last_gaps": [(int(i), int(d[i])) for i in gaps[-10:]]}
