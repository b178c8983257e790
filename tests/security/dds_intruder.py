"""An outsider on a session's domain (no enclave, PyPI Cyclone): ``python dds_intruder.py DOMAIN SECONDS``
publishes ``/wing/command`` (joint ``a``, which the plant does not know) at 100 Hz for SECONDS or until
SIGINT/SIGTERM; prints ``{"ready": true}`` once its publisher exists, then at the end ``{"sent": n,
"matched": m}`` (m: the most session readers it ever matched)."""

from __future__ import annotations

import json
import signal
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
    stop = [False]
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, frame: stop.__setitem__(0, True))
    print(json.dumps({"ready": True}), flush=True)
    sent = matched = 0
    t_end = time.monotonic() + seconds
    while time.monotonic() < t_end and not stop[0]:
        pub.publish(make("sensor_msgs/msg/JointState", name=["a"], position=[1.0]))
        sent += 1
        matched = max(matched, pub.get_subscription_count())
        be.spin_once(0.01)
    be.shutdown()
    print(json.dumps({"sent": sent, "matched": matched}))


if __name__ == "__main__":
    main()
