"""Turning a student's practica code into artefacts for a real ROS install (``practica export``)."""

from .ros2_package import ExportError, export_ros2_package

__all__ = ["ExportError", "export_ros2_package"]
