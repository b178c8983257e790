"""An rclpy node of a secure session (run by test_security_rclpy.py): ``pub|sub TOPIC SECONDS``; prints one
JSON line: messages sent or received, or the error that stopped it. Node name: ``PROBE_NODE``."""

from __future__ import annotations

import json
import os
import sys
import time


def main() -> None:
    mode, topic, secs = sys.argv[1], sys.argv[2], float(sys.argv[3])
    out: dict[str, object] = {"mode": mode, "topic": topic}
    try:
        import rclpy
        from sensor_msgs.msg import JointState

        rclpy.init()
        node = rclpy.create_node(os.environ.get("PROBE_NODE", f"probe_{mode}"))
        end = time.monotonic() + secs
        if mode == "pub":
            pub = node.create_publisher(JointState, topic, 10)
            n = 0
            while time.monotonic() < end:
                pub.publish(JointState(name=["a"], position=[float(n)]))
                n += 1
                rclpy.spin_once(node, timeout_sec=0.05)
            out["sent"] = n
        else:
            got: list[float] = []
            node.create_subscription(JointState, topic, lambda m: got.append(m.position[0]), 10)
            while time.monotonic() < end:
                rclpy.spin_once(node, timeout_sec=0.05)
            out["received"] = len(got)
        node.destroy_node()
        rclpy.shutdown()
    except Exception as exc:  # the refusals under test surface as exceptions: report them
        out["error"] = f"{type(exc).__name__}: {str(exc).splitlines()[0][:300]}"
    print(json.dumps(out), flush=True)


if __name__ == "__main__":
    main()
