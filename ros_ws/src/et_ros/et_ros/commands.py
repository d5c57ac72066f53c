"""A task's control input as a ROS message (:class:`et_core.tasks.graph.CommandSpec`): one codec
per command kind, so the simulator, the server and the agents carry any task's ``u_i`` without
knowing the task.

- ``twist``: ``geometry_msgs/Twist`` ``u = [linear.x m/s, angular.z rad/s]`` (pushing's
  differential-drive robots); applied inputs as ``TwistStamped``.
- ``wrench``: ``geometry_msgs/Wrench`` ``u = [force.x N, force.y N]`` in the world frame
  (transport's attached agents); applied inputs as ``WrenchStamped``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from geometry_msgs.msg import Twist, TwistStamped, Wrench, WrenchStamped


@dataclass(frozen=True)
class CommandCodec:
    """The messages of one command kind and the ``u (2,)`` <-> message conversions."""

    kind: str
    message: type
    stamped: type

    def encode(self, u, stamped: bool = False) -> Any:
        """A message carrying ``u``; ``stamped``: the stamped variant (header left to fill)."""
        msg = self.stamped() if stamped else self.message()
        body = _body(msg)
        if self.kind == "twist":
            body.linear.x, body.angular.z = float(u[0]), float(u[1])
        else:
            body.force.x, body.force.y = float(u[0]), float(u[1])
        return msg

    def decode(self, msg: Any) -> tuple[float, float]:
        """``u`` from a plain or stamped message of this kind."""
        body = _body(msg)
        if self.kind == "twist":
            return body.linear.x, body.angular.z
        return body.force.x, body.force.y


def _body(msg: Any) -> Any:
    """The plain message inside a stamped one (or the message itself)."""
    for name in ("twist", "wrench"):
        if hasattr(msg, name) and hasattr(msg, "header"):
            return getattr(msg, name)
    return msg


CODECS = {
    "twist": CommandCodec("twist", Twist, TwistStamped),
    "wrench": CommandCodec("wrench", Wrench, WrenchStamped),
}


def codec(kind: str) -> CommandCodec:
    """The codec of command ``kind``; a ValueError naming the kinds otherwise."""
    if kind not in CODECS:
        raise ValueError(f"unknown command kind {kind!r}; known: {', '.join(CODECS)}")
    return CODECS[kind]


__all__ = ["CODECS", "CommandCodec", "codec"]
