"""The SST suite's interface contract, plus the libraries every package shares.

The contract (this package's top level)::

    from sst_msgs_py import ACTUATOR_COMMANDS, JOINT_NAMES, BASE_FRAME, qos_profile, MessageError

* :mod:`.topics`: every topic's name, ROS message type and QoS kind (:class:`TopicSpec`), frame ids,
  joint names; no rclpy.
* :mod:`.qos`: the rclpy QoS profile of each kind (:func:`qos_profile` = ``qos.profile``,
  :func:`input_profile`).
* :mod:`.conversions`: standard messages <-> numpy, validated (:class:`MessageError`).
* :mod:`.msg_definitions`: full ``ros2msg`` definitions and type hashes of message types.

Shared libraries (subpackages): :mod:`.node` (the node framework: parameters, diagnostics,
``run_node``), :mod:`.bag` (rosbag2 MCAP record / replay / tools), :mod:`.testing` (test harness).
Names other than the topic specs are imported on first use.
"""

from ._exports import lazy_exports
from .topics import (
    ACTUATOR_COMMANDS,
    ALL_TOPICS,
    BASE_FRAME,
    BY_NAME,
    CLOCK,
    COMPENSATED_TARGET,
    DEFLECTED_ORIENTATION,
    DEFLECTION,
    DIAGNOSTICS,
    FORWARD_COMMANDS,
    JOINT_NAMES,
    JOINT_STATES,
    MARKERS,
    MEASURED_ORIENTATION,
    STIFFNESS_MATRIX,
    TARGET_ORIENTATION,
    TARGET_ORIENTATION_STAMPED,
    TARGET_STATUS,
    TOOL_FRAME,
    TRACKING_ERROR,
    WRENCH,
    TopicSpec,
)

_CONVERSIONS = (
    "MessageError", "quaternion_to_array", "validated_quaternion", "validated_quaternion_tuple",
    "array_to_quaternion", "quaternion_stamped", "vector3_to_array", "array_to_vector3", "vector3_stamped",
    "wrench_to_arrays", "wrench_floats", "joint_state", "joint_state_arrays", "joint_state_floats",
    "matrix_to_multiarray", "multiarray_to_matrix", "vector_to_multiarray", "key_values", "format_value",
)
_EXPORTS = {
    **{name: "conversions" for name in _CONVERSIONS},
    "qos_profile": "qos:profile", "input_profile": "qos", "INPUT_DEPTH": "qos",
    "message_definition": "msg_definitions", "type_description_hash": "msg_definitions",
    "UnknownMessageTypeError": "msg_definitions",
}
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)

__all__ = [
    "ACTUATOR_COMMANDS", "ALL_TOPICS", "BASE_FRAME", "BY_NAME", "CLOCK", "COMPENSATED_TARGET",
    "DEFLECTED_ORIENTATION", "DEFLECTION", "DIAGNOSTICS", "FORWARD_COMMANDS", "JOINT_NAMES", "JOINT_STATES",
    "MARKERS", "MEASURED_ORIENTATION", "STIFFNESS_MATRIX", "TARGET_ORIENTATION", "TARGET_ORIENTATION_STAMPED",
    "TARGET_STATUS", "TOOL_FRAME", "TRACKING_ERROR", "WRENCH", "TopicSpec", *sorted(_EXPORTS),
]
