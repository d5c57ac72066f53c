"""Robot mode's safety layer on an agent node (rclpy): the mocap pose, the e-stop topic and
its latch file, the reset service and the watchdog that holds the robot at zero.

The decisions are ``et_agent.safety.SafetyLayer``'s; this module only connects it.
"""

from __future__ import annotations

from collections.abc import Callable

from et_ros.qos import LATCHED
from geometry_msgs.msg import PoseStamped
from rclpy.qos import qos_profile_sensor_data
from std_msgs.msg import Bool
from std_srvs.srv import Trigger

from et_agent.contract import AgentParameters
from et_agent.safety import LatchFile, SafetyConfig, SafetyLayer

WATCHDOG_PERIOD_S = 0.1
"""How often the safety watchdog looks for a reason to hold the robot (steady clock) [s]."""


def safety_config(p: AgentParameters, policy) -> SafetyConfig:
    """The safety layer's bounds from the parameters and the policy's trained ones."""
    workspace = list(p.workspace)
    if len(workspace) not in (1, 4):
        raise ValueError(f"workspace needs [x_min, y_min, x_max, y_max], got {workspace}")
    return SafetyConfig(
        control_low=tuple(policy.metadata["control_low"]),
        control_high=tuple(policy.metadata["control_high"]),
        max_speed_mps=p.max_speed_mps or None,
        max_turn_rate_radps=p.max_turn_rate_radps or None,
        stale_after_s=p.watchdog_s,
        use_estop=p.use_estop,
        estop_timeout_s=p.estop_timeout_s,
        workspace=tuple(workspace) if len(workspace) == 4 else None,
    )


class SafetyWiring:
    """The safety layer ``layer`` of ``node``, fed from its topics."""

    def __init__(
        self,
        node,
        p: AgentParameters,
        policy,
        now_s: Callable[[], float],
        hold: Callable[[], None],
    ) -> None:
        """``now_s``: the node's steady time; ``hold()``: send the robot a zero command."""
        self.node, self.now_s, self.hold = node, now_s, hold
        config = safety_config(p, policy)
        node.create_subscription(
            PoseStamped, p.mocap_pose_topic, self.on_pose, qos_profile_sensor_data
        )
        # Every e-stop publisher must be heard, whatever its QoS: the latched (transient-local,
        # reliable) subscription gets a stop published before we started, and a best-effort
        # volatile one matches every other publisher (a volatile or best-effort publisher does
        # not match the latched subscription, and its stop would be silently lost).
        node.create_subscription(Bool, p.estop_topic, self.on_estop, LATCHED)
        node.create_subscription(Bool, p.estop_topic, self.on_estop, qos_profile_sensor_data)
        # The deliberate reset of the latched e-stop (refused while a source still says stop).
        node.create_service(Trigger, "~/reset_estop", self.on_reset_estop)
        node.create_timer(WATCHDOG_PERIOD_S, self.watchdog, clock=node.steady)
        self.reasons: list[str] = []
        self.layer = SafetyLayer(config)
        self.latch = LatchFile(p.latch_file) if p.latch_file else None
        if self.latch is not None and self.latch.engaged():
            self.layer.state.estop_engaged = True
            node.get_logger().error(
                f"e-stop engaged before this agent started ({p.latch_file}): stopped until a reset"
            )

    def on_pose(self, msg: PoseStamped) -> None:
        self.layer.on_pose(self.now_s(), msg.pose.position.x, msg.pose.position.y)

    def on_estop(self, msg: Bool) -> None:
        if msg.data and not self.layer.state.estop_engaged:
            self.node.get_logger().error("e-stop engaged: stopping")
            if self.latch is not None:
                self.latch.save(True)
        self.layer.on_estop(self.now_s(), msg.data)

    def on_reset_estop(self, request: Trigger.Request, response: Trigger.Response):
        response.success, response.message = self.layer.reset_estop(self.now_s())
        if response.success and self.latch is not None:
            self.latch.save(False)
        # (rclpy refuses two severities from one logging call site: two calls.)
        if response.success:
            self.node.get_logger().warning(f"e-stop reset requested: {response.message}")
        else:
            self.node.get_logger().error(f"e-stop reset requested: {response.message}")
        return response

    def watchdog(self) -> None:
        reasons = self.layer.stop_reasons(self.now_s())
        if reasons:
            if reasons != self.reasons:
                self.node.get_logger().warning(f"robot held at zero: {'; '.join(reasons)}")
            self.hold()
        self.reasons = reasons
