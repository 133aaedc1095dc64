"""A lossy, delaying link for joint states, as a process of its own (so that the test process's
work does not add to its delay): `python lossy_relay.py IN OUT DROP MAX_DELAY_S SEED`.

Forwards IN to OUT (best effort both, CDR bytes as they came), dropping DROP of the messages
(seeded) and delaying each other one uniformly in [0, MAX_DELAY_S] (wall clock; order may
change, as on a real link). It also measures what the link really was: the age of each state
when it goes out, wall time minus its stamp (real-time simulator: simulated time runs with the
wall clock), less the smallest such difference (the clocks' offset). On SIGINT/SIGTERM it prints
one JSON line with its figures and exits 0.
"""

import json
import os
import signal
import sys
import time

import numpy as np


def main(argv):
    src, dst, drop, max_delay, seed = argv[1], argv[2], float(argv[3]), float(argv[4]), \
        int(argv[5])
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    import rclpy
    from rclpy.experimental import EventsExecutor
    from sensor_msgs.msg import JointState

    from pma_description.ros_common import BEST_EFFORT_QOS

    rclpy.init(signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    node = rclpy.create_node("lossy_relay")
    rng = np.random.default_rng(seed)
    pub = node.create_publisher(JointState, dst, BEST_EFFORT_QOS)
    queue = []                    # (due, stamp_ns, bytes)
    stats = {"received": 0, "dropped": 0, "sent": 0, "delays": [], "late": []}
    sent_at = []                  # (wall s, stamp s) of each message sent

    def on_state(data):
        stats["received"] += 1
        if rng.random() < drop:
            stats["dropped"] += 1
            return
        delay = rng.uniform(0.0, max_delay)
        stats["delays"].append(delay)
        # header.stamp is the first field after the 4-byte CDR encapsulation
        sec = int.from_bytes(data[4:8], "little", signed=True)
        nsec = int.from_bytes(data[8:12], "little")
        queue.append((time.monotonic() + delay, sec * 1_000_000_000 + nsec, data))

    node.create_subscription(JointState, src, on_state, BEST_EFFORT_QOS, raw=True)
    stop = {"flag": False}
    signal.signal(signal.SIGINT, lambda *a: stop.update(flag=True))
    signal.signal(signal.SIGTERM, lambda *a: stop.update(flag=True))
    executor = EventsExecutor()
    executor.add_node(node)
    while not stop["flag"]:
        wait = 0.01
        if queue:
            wait = max(0.0, min(wait, min(q[0] for q in queue) - time.monotonic()))
        executor.spin_once(timeout_sec=wait)
        now = time.monotonic()
        due = sorted((q for q in queue if q[0] <= now), key=lambda q: q[0])
        if due:
            queue[:] = [q for q in queue if q[0] > now]
            for t_due, stamp, data in due:
                pub.publish(data)
                stats["sent"] += 1
                stats["late"].append(now - t_due)
                sent_at.append((time.time(), stamp * 1e-9))
    if sent_at:
        lag = np.array([w - s for w, s in sent_at])
        stats["ages"] = (lag - lag.min()).tolist()
    print(json.dumps(stats), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
