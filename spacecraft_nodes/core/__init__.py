"""Functional core: models, discretisation, control, noise, link, estimators, detectors.

Nothing in this package imports rclpy; every module is tested directly (tests/core).
"""
