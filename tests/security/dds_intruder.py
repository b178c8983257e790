"""An outsider on a session's domain (no enclave, PyPI Cyclone): ``python dds_intruder.py DOMAIN SECONDS``
publishes ``/wing/command`` (joint ``a``, which the plant does not know) at 100 Hz; prints ``{"sent": n,
"matched": m}`` (m: the most session readers it ever matched)."""

from __future__ import annotations

import json
import sys
import time

from wingtunnel.msgs.convert import make
from wingtunnel.msgs.topics import topic_spec
from wingtunnel.transport.dds import DdsBackend


def main() -> None:
    domain, seconds = int(sys.argv[1]), float(sys.argv[2])
    be = DdsBackend(domain_id=domain)
    pub = be.create_node("intruder").create_publisher("sensor_msgs/msg/JointState", "/wing/command",
                                                      topic_spec("/wing/command").qos)
    sent = matched = 0
    t_end = time.monotonic() + seconds
    while time.monotonic() < t_end:
        pub.publish(make("sensor_msgs/msg/JointState", name=["a"], position=[1.0]))
        sent += 1
        matched = max(matched, pub.get_subscription_count())
        be.spin_once(0.01)
    be.shutdown()
    print(json.dumps({"sent": sent, "matched": matched}))


if __name__ == "__main__":
    main()
