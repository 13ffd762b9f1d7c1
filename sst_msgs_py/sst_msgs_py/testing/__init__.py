"""Test support shared by every package's tests and the scripts.

* :mod:`.ros`: :class:`~.ros.RosHarness` (a private rclpy context with a probe node), node processes
  (:func:`~.ros.start_node`, :func:`~.ros.stop_process`), diagnostics and orientation helpers.
* :mod:`.ament_layout`: checks of an ament_python package's source and installed layout (no rclpy).
"""
