"""The simulated drive: the servo model behind ``motor_driver_node`` (pure numpy, no rclpy)."""

from .servo_model import ServoModel, ServoParams

__all__ = ["ServoModel", "ServoParams"]
