"""Scenario environments on highway-env and the dashcam camera."""
