"""Simulated world: table, Kinova MICO arm, objects, RGB-D camera, robot skills, data sets."""
