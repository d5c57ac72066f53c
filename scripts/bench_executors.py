"""CPU per received message of a raw subscription, in each executor ``et_ros.main`` can spin.

    python scripts/bench_executors.py --runs 5 --messages 6000

A publisher process sends ``--messages`` PoseStamped samples over 4 topics at ``--rate-hz`` (the
simulator's mocap stream in the real-time graph: 4 bodies x 150 Hz); a subscriber process per
executor (one after the other, never side by side) takes them raw, as the recorder does, and
reports the CPU time its process spent from the first sample to the last. Prints a table of the
median over ``--runs`` runs and the ratio to the SingleThreadedExecutor. Loopback only, own
domain id.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

TOPICS = 4


def publish(messages: int, rate_hz: float) -> None:
    import rclpy
    from geometry_msgs.msg import PoseStamped
    from rclpy.qos import qos_profile_sensor_data

    rclpy.init()
    node = rclpy.create_node(f"bench_executors_pub_{os.getpid()}")
    publishers = [
        node.create_publisher(PoseStamped, f"/bench_executors/body{i}", qos_profile_sensor_data)
        for i in range(TOPICS)
    ]
    while any(p.get_subscription_count() == 0 for p in publishers):
        time.sleep(0.05)
    time.sleep(0.5)
    msg, period_s = PoseStamped(), TOPICS / rate_hz
    next_s = time.monotonic()
    for _ in range(messages // TOPICS):
        for publisher in publishers:
            publisher.publish(msg)
        next_s += period_s
        time.sleep(max(0.0, next_s - time.monotonic()))
    time.sleep(1.0)
    rclpy.shutdown()


def subscribe(executor: str, messages: int, timeout_s: float) -> None:
    import rclpy
    from et_ros.main import EXECUTORS
    from geometry_msgs.msg import PoseStamped
    from rclpy.qos import qos_profile_sensor_data

    rclpy.init()
    node = rclpy.create_node(f"bench_executors_sub_{os.getpid()}")
    seen = {"count": 0, "first_cpu_s": None, "last_cpu_s": None}

    def on_message(data: bytes) -> None:
        now = time.process_time()
        if seen["first_cpu_s"] is None:
            seen["first_cpu_s"] = now
        seen["count"] += 1
        seen["last_cpu_s"] = now

    for i in range(TOPICS):
        node.create_subscription(
            PoseStamped, f"/bench_executors/body{i}", on_message, qos_profile_sensor_data, raw=True
        )
    node.create_timer(0.2, lambda: None)  # the recorder's discovery timer
    spinner = EXECUTORS[executor]()
    spinner.add_node(node)
    deadline = time.monotonic() + timeout_s
    while seen["count"] < messages and time.monotonic() < deadline:
        spinner.spin_once(timeout_sec=0.1)
    spent = (seen["last_cpu_s"] or 0.0) - (seen["first_cpu_s"] or 0.0)
    print(json.dumps({"received": seen["count"], "cpu_s": spent}), flush=True)
    rclpy.shutdown()


def one_run(executor: str, args: argparse.Namespace, env: dict) -> dict:
    me = [
        sys.executable,
        __file__,
        "--messages",
        str(args.messages),
        "--rate-hz",
        str(args.rate_hz),
    ]
    sub = subprocess.Popen([*me, "--role", "sub", "--executor", executor], env=env,
                           stdout=subprocess.PIPE, text=True)  # fmt: skip
    pub = subprocess.Popen([*me, "--role", "pub"], env=env)
    pub.wait(timeout=args.timeout_s)
    out, _ = sub.communicate(timeout=args.timeout_s)
    return json.loads(out.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=5, help="runs per executor (median)")
    parser.add_argument("--messages", type=int, default=6000, help="samples per run")
    parser.add_argument("--rate-hz", type=float, default=600.0, help="samples per second")
    parser.add_argument("--timeout-s", type=float, default=120.0, help="per process")
    parser.add_argument("--role", choices=["bench", "pub", "sub"], default="bench")
    parser.add_argument("--executor", default="single")
    args = parser.parse_args()
    if args.role == "pub":
        return publish(args.messages, args.rate_hz)
    if args.role == "sub":
        return subscribe(args.executor, args.messages, args.timeout_s)
    from et_ros.main import EXECUTORS

    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.setdefault("ROS_DOMAIN_ID", "91")
    per_message_us: dict[str, list[float]] = {name: [] for name in EXECUTORS}
    received: dict[str, list[int]] = {name: [] for name in EXECUTORS}
    for run in range(args.runs):
        for name in EXECUTORS:  # interleaved, so a change in the machine's load hits both
            result = one_run(name, args, env)
            per_message_us[name].append(1e6 * result["cpu_s"] / max(result["received"], 1))
            received[name].append(result["received"])
            print(f"run {run} {name}: {result}", file=sys.stderr)
    base = statistics.median(per_message_us["single"])
    print(f"\n{args.messages} raw PoseStamped samples at {args.rate_hz:g}/s, median of {args.runs}")
    # A best-effort subscriber that cannot keep up loses samples: a low count means the
    # machine was too busy for the figure to mean anything.
    print("| executor | CPU per message [us] | runs [us] | vs single | received (min of runs) |")
    print("|---|---:|---|---:|---:|")
    for name, values in per_message_us.items():
        median = statistics.median(values)
        runs = ", ".join(f"{v:.0f}" for v in values)
        print(
            f"| {name} | {median:.0f} | {runs} | {median / base:.2f}x | "
            f"{min(received[name])} of {args.messages} |"
        )


if __name__ == "__main__":
    main()
