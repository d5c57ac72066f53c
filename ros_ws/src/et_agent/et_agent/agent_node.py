"""Agent node: one robot's event-triggered policy.

On each ``/et/broadcast`` (step k) it asks its own ``/et/request_fields/<robot>`` (peer-to-peer:
its peers, ``et_agent.peer_node``) for the agents and fields its previous communication inputs
selected (async; what is not answered within ``request_budget_s`` is not received), builds
``O_i`` as the batched simulator does, runs its actor, publishes its command (the task's kind:
pushing ``Twist`` on ``/<robot>/cmd_vel``, transport ``Wrench`` on ``/<robot>/cmd_wrench``) and
``/et/agent_steps``, and keeps ``c_i, d_i`` for step k+1; zero when the broadcast goes stale.
"""

from __future__ import annotations

import itertools
import sys

import numpy as np
import rclpy
from et_core.config import load_task_config
from et_core.layout import PolicyError
from et_core.names import AGENT_STEPS, BROADCAST, agent_node_name
from et_core.runtime import load_runtime
from et_core.tasks import command_spec
from et_interfaces.msg import AgentStep, PayloadBroadcast
from et_interfaces.srv import RequestFields
from et_ros.commands import codec
from et_ros.main import run_nodes
from et_ros.params import declare
from et_ros.qos import RELIABLE, RELIABLE_PUBLISHED
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node

from et_agent.agent_logic import (
    AgentLogic,
    BroadcastKind,
    PendingStep,
    StepCycle,
)
from et_agent.contract import DERIVED, AgentParameters, stamped_command
from et_agent.peer_node import field_client
from et_agent.safety_wiring import SafetyWiring
from et_agent.stepping import StepDecider


class AgentNode(Node):
    """Agent ``agent_index`` commanding robot ``robot_name``."""

    def __init__(
        self, name: str = "et_agent", namespace: str | None = None, overrides: list | None = None
    ) -> None:
        super().__init__(name, namespace=namespace, parameter_overrides=overrides or [])
        p = declare(self, AgentParameters, derived=DERIVED)
        self.index = p.agent_index
        self.cycle = StepCycle(p.request_budget_s)
        self.config = load_task_config(p.task)
        policy_dir = p.policy
        if not policy_dir:
            raise PolicyError("parameter 'policy' (a policy directory) is required")
        # The torch-free runtime (et_core.runtime): a robot needs neither torch nor a simulator.
        policy = load_runtime(policy_dir)
        policy.check_task(self.config.task, self.config.num_agents)
        layout = policy.layout
        self.logic = AgentLogic(self.index, self.config, policy, layout)
        self.decider = StepDecider(self.logic, self.config.num_agents, layout)
        n = self.config.num_agents
        self.robot_name = p.robot_name
        self.stale_after_s = p.stale_after_s
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        # Robot mode: commands go through the safety layer; dry-run publishes previews only.
        self.dry_run, cmd_topic = p.dry_run, p.cmd_topic
        if self.dry_run and not cmd_topic.endswith("_preview"):
            raise ValueError(f"dry_run publishes to a *_preview topic only, not {cmd_topic}")
        kind = command_spec(self.config).kind
        self.codec, self.stamped = codec(kind), stamped_command(p.cmd_type, kind, self.config.task)
        self.cmd_pub = self.create_publisher(
            self.codec.stamped if self.stamped else self.codec.message, cmd_topic, 10
        )
        self.safety_io = (
            SafetyWiring(self, p, policy, self.now_s, lambda: self.publish_command(np.zeros(2)))
            if p.safety
            else None
        )
        self.safety = self.safety_io.layer if self.safety_io is not None else None
        self.step_pub = self.create_publisher(AgentStep, AGENT_STEPS, RELIABLE_PUBLISHED)
        self.client = field_client(self, p, self.cycle.budget_s)  # the server's, or the peers
        self.create_subscription(PayloadBroadcast, BROADCAST, self.on_broadcast, RELIABLE)
        self.last_broadcast_s: float | None = None
        self.last_step_msg: AgentStep | None = None
        # Runs only while a step waits for its answer (started by the broadcast, cancelled when
        # the step is decided): polling at 200 Hz between steps cost each agent about a tenth
        # of a core in real time, which a flooded 2-core machine does not have.
        self.pending_timer = self.create_timer(
            0.005, self.check_pending, clock=self.steady, autostart=False
        )
        self.create_timer(0.1, self.watchdog, clock=self.steady)
        self.stopped = True
        self.get_logger().info(
            f"ready: agent {self.index} of {n}, robot {self.robot_name}, policy {policy_dir} "
            f"({policy.comm_mode}, numpy runtime), Python {sys.version.split()[0]}"
        )

    def publish_command(self, u: np.ndarray) -> np.ndarray:
        """Send ``u`` (through the safety layer in robot mode); returns what was sent."""
        if self.safety is not None:
            u, _ = self.safety.filter(self.now_s(), u)
        msg = self.codec.encode(u, stamped=self.stamped)
        if self.stamped:
            msg.header.stamp = self.get_clock().now().to_msg()
            msg.header.frame_id = self.robot_name
        self.cmd_pub.publish(msg)
        return u

    def now_s(self) -> float:
        return self.steady.now().nanoseconds * 1e-9

    def on_broadcast(self, msg: PayloadBroadcast) -> None:
        kind = self.cycle.classify(msg.episode, msg.step)
        if kind is BroadcastKind.DECIDED:
            # Re-sent because the simulator still waits: our decision may have been lost (a
            # writer not yet matched to the simulator's reader). Send the same one again.
            if self.last_step_msg is not None:
                self.step_pub.publish(self.last_step_msg)
            return
        if kind is BroadcastKind.DECIDING:
            return  # the server re-sent the step we are deciding
        if self.cycle.pending is not None:
            self.finish(answer=None)  # a new step arrived first: act on what we have
        self.last_broadcast_s = self.now_s()
        if self.safety is not None:
            self.safety.on_broadcast(self.last_broadcast_s)
        agent_mask, field_mask = self.logic.request_for(msg.step)
        request = RequestFields.Request(
            requester=self.index,
            step=msg.step,
            agent_mask=agent_mask.tolist(),
            field_mask=field_mask.tolist(),
        )
        self.cycle.start(
            PendingStep(msg.episode, msg.step, self.now_s(), agent_mask, field_mask, msg, request)
        )
        self.pending_timer.reset()
        self.send_pending_request()

    def send_pending_request(self) -> None:
        """Send the pending step's request once the field server is available (the check
        timer retries within the answer budget: right after start-up it may not be yet)."""
        if not self.client.service_is_ready():
            return
        pending = self.cycle.pending
        pending.future = self.client.call_async(pending.request)
        pending.future.add_done_callback(lambda f, m=pending.broadcast: self.on_answer(m, f))

    def on_answer(self, msg: PayloadBroadcast, future) -> None:
        if not self.cycle.is_pending(msg):
            return  # too late: the step was already decided without it
        self.finish(answer=future.result())

    def check_pending(self) -> None:
        pending = self.cycle.pending
        if pending is None:
            return
        if self.cycle.overdue(self.now_s()):
            sent = pending.future is not None
            self.get_logger().warning(
                f"step {pending.step}: "
                + ("no answer" if sent else "field server not available")
                + f" within {self.cycle.budget_s * 1e3:.0f} ms",
                throttle_duration_sec=1.0,
            )
            self.finish(answer=None)
        elif pending.future is None:
            self.send_pending_request()

    def finish(self, answer: RequestFields.Response | None) -> None:
        pending = self.cycle.take()
        self.pending_timer.cancel()
        if answer is not None and self.safety is not None:
            self.safety.on_answer(self.now_s())
        decoded = self.decider.decode(answer)
        if decoded.error is not None:
            self.get_logger().warning(f"step {pending.step}: request rejected: {decoded.error}")
        msg = pending.broadcast
        decision = self.decider.decide(msg.values, decoded)
        self.publish_command(decision.u)
        self.stopped = False
        step = AgentStep(
            episode=msg.episode,
            step=msg.step,
            agent=self.index,
            control=decision.u.tolist(),
            comm_agents=decision.c.tolist(),
            comm_fields=decision.d.tolist(),
            latency_ms=(self.now_s() - pending.received_at_s) * 1e3,
            missed_fields=decoded.missed_fields(pending),
        )
        step.header = msg.header
        self.step_pub.publish(step)
        self.last_step_msg = step

    def watchdog(self) -> None:
        stale = (
            self.last_broadcast_s is None
            or self.now_s() - self.last_broadcast_s > self.stale_after_s
        )
        if stale and not self.stopped:
            self.get_logger().warning("broadcast stale: stopping the robot")
            self.stop()

    def stop(self) -> None:
        msg = self.codec.encode((0.0, 0.0), stamped=self.stamped)
        if self.stamped:
            msg.header.stamp = self.get_clock().now().to_msg()
        self.cmd_pub.publish(msg)
        self.stopped = True

    def final_stop(self, ack_timeout_s: float = 0.5) -> None:
        """The zero command on exit, delivered before the publisher goes: reliable readers
        acknowledge it (a writer destroyed right after publishing can take the sample with
        it: seen, the robots then kept their last command)."""
        self.stop()
        self.cmd_pub.wait_for_all_acked(Duration(seconds=ack_timeout_s))


def stop_robot(node: AgentNode) -> None:
    """The final zero command, while the context can still publish it."""
    if rclpy.ok():
        node.final_stop()


def default_node_name(argv: list[str]) -> str:
    """``et_agent_<robot>``, from the ``robot_name`` (else ``agent_index``) parameter given on
    the command line, so that one ``ros2 run et_agent agent_node ...`` per robot gives unique
    node names without a remap (a ``__node:=`` remap still wins)."""
    values = {}
    for flag, item in itertools.pairwise(argv):
        if flag in ("-p", "--param") and ":=" in item:
            key, value = item.split(":=", 1)
            values[key] = value
    robot = values.get("robot_name", f"robot_{values.get('agent_index', '0')}")
    return agent_node_name(robot)


def main(args: list[str] | None = None) -> None:
    argv = sys.argv if args is None else args
    name = default_node_name(list(argv))
    run_nodes("et_agent", lambda: [AgentNode(name=name)], args, on_exit=stop_robot)


if __name__ == "__main__":
    main()
