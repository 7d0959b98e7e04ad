"""Where things are in the world, written once (metres, z up, origin at the robot base, table top).

The robot stands at the origin facing +x; the camera stands on the user's side (+x), looking
back at the robot, so image right is world +y and the robot's own left is also world +y.
"""

from __future__ import annotations

import math

# Objects are sampled in an annulus sector in front of the arm, inside what the MICO reaches
# with a top-down or forward grasp (reach 0.70 m from the shoulder axis, reference/mico.md §4).
WORKSPACE_R_MIN = 0.24
WORKSPACE_R_MAX = 0.52
WORKSPACE_HALF_ANGLE = math.radians(60.0)

# The table top is the plane z = 0; the table spans this rectangle (x_min, x_max, y_min, y_max).
TABLE_EXTENT = (-0.30, 1.00, -0.75, 0.75)
TABLE_THICKNESS = 0.05

# Kinect-like RGB-D camera on the user's side, looking at the workspace and the robot.
# Tuned so the workspace fills the middle of the image (pixel rows about 160-370 at 640x480, objects
# 0.78-1.11 m away) with the arm's base in view above it.
CAMERA_POSITION = (0.92, 0.0, 0.78)
CAMERA_TARGET = (0.24, 0.0, 0.0)
CAMERA_SIZE = (640, 480)
# Kinect v1 colour camera: about 525 px focal length at 640x480 (the usual OpenNI default).
CAMERA_FOCAL_640 = 525.0
CAMERA_NEAR, CAMERA_FAR = 0.1, 5.0


def in_workspace(x: float, y: float) -> bool:
    """True where the arm can reach an object standing at (x, y)."""
    r = math.hypot(x, y)
    return WORKSPACE_R_MIN <= r <= WORKSPACE_R_MAX and abs(math.atan2(y, x)) <= WORKSPACE_HALF_ANGLE
