"""QoS profiles of the contract, chosen on purpose.

* ``reliable``: RELIABLE, VOLATILE, KEEP_LAST 10. Commands, states and results: a
  lost target or command would silently desynchronise the loop; VOLATILE because a
  late joiner must not act on a stale target.
* ``sensor_data``: rclpy's sensor-data profile (BEST_EFFORT, KEEP_LAST 5) for the
  tool wrench: a high-rate measurement where the newest sample is what matters.
* ``clock``: RELIABLE, KEEP_LAST 1, as rclpy's own /clock subscription expects.
"""

from __future__ import annotations

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)

from .topics import TopicSpec

RELIABLE = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
)
SENSOR_DATA = qos_profile_sensor_data
CLOCK = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
)

_BY_KIND = {"reliable": RELIABLE, "sensor_data": SENSOR_DATA, "clock": CLOCK}


def profile(spec: TopicSpec) -> QoSProfile:
    """The rclpy QoS profile of a contract topic."""
    return _BY_KIND[spec.qos]
