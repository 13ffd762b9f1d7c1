"""QoS profiles of the contract, chosen on purpose.

* ``reliable``: RELIABLE, VOLATILE, KEEP_LAST 10. Commands, states and results: a
  lost target or command would silently desynchronise the loop; VOLATILE because a
  late joiner must not act on a stale target.
* ``sensor_data``: rclpy's sensor-data profile (BEST_EFFORT, KEEP_LAST 5) for the
  tool wrench and the tool sensor's ``tool_imu`` (the profile IMU drivers offer): a
  high-rate measurement where the newest sample is what matters.
* ``clock``: RELIABLE, KEEP_LAST 1, as rclpy's own /clock subscription expects.

Publishers offer these profiles. A node subscribing an input where every message is a
request that must be answered (targets, actuator commands) uses :func:`input_profile`:
the same policies with a deep queue. DDS acknowledges a reliable sample once it is in the
reader's queue, so with KEEP_LAST 10 a node whose executor is busy for a moment (the whole
loop in one process, a loaded machine) would silently overwrite all but the last 10
(``tests/test_reliability_load.py``). Depth does not enter QoS compatibility.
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

INPUT_DEPTH = 1000
"""Queue depth of :func:`input_profile` (1 s of targets at 1 kHz)."""
RELIABLE_INPUT = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST,
    depth=INPUT_DEPTH,
)

_BY_KIND = {"reliable": RELIABLE, "sensor_data": SENSOR_DATA, "clock": CLOCK}


def profile(spec: TopicSpec) -> QoSProfile:
    """The rclpy QoS profile of a contract topic."""
    return _BY_KIND[spec.qos]


def input_profile(spec: TopicSpec) -> QoSProfile:
    """A node's subscription profile for an input that must never be dropped: reliable topics get a
    KEEP_LAST :data:`INPUT_DEPTH` queue, other kinds their contract profile."""
    return RELIABLE_INPUT if spec.qos == "reliable" else _BY_KIND[spec.qos]
