"""Dashcam camera: first-person frames drawn with OpenCV from the ground truth, plus top-down views."""
