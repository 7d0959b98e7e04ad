"""The scene nodes that `refground view` and `refground app` both draw.

`SceneNodes` owns `/scene/table`, `/scene/points` (the camera's coloured point cloud, world
frame), `/scene/camera` (the camera frustum with a thumbnail of its image) and `/robot` (the
arm drawn from its URDF); `show_frame` puts a rendered frame on screen, `show_arm` poses the arm
like the simulated one.
"""

from __future__ import annotations

import math

import numpy as np
import viser

from app.web.arm import ArmView
from app.web.cloud import RGBDFrame, world_cloud
from sim import CameraConfig, World, layout
from sim.mico import URDF_PATH
from sim.world import TABLE_RGBA

FRUSTUM_COLOR = (40, 90, 200)
# The browser's first view: from the user's side (+x), above and to the left of the camera, so
# that the workspace, the arm behind it and the camera frustum are all in sight.
VIEW_POSITION = (1.30, -0.70, 0.83)
VIEW_LOOK_AT = (0.45, 0.12, 0.12)


class SceneNodes:
    """Table, point cloud, camera frustum and arm in one server's scene.

    max_points bounds the cloud sent to the browser; point_size is in metres.
    """

    def __init__(
        self,
        server: viser.ViserServer,
        camera: CameraConfig,
        max_points: int = 80_000,
        point_size: float = 0.005,
    ) -> None:
        self.server = server
        self.max_points = max_points
        scene = server.scene
        scene.set_up_direction("+z")
        # Plain lights, no shadows, no environment map: a browser without a GPU (software WebGL,
        # as headless Chromium here) draws the scene at tens of frames per second instead of one.
        scene.configure_default_lights(enabled=True, cast_shadow=False)
        scene.configure_environment_map(None)
        x0, x1, y0, y1 = layout.TABLE_EXTENT
        thickness = layout.TABLE_THICKNESS
        # Its top 2 mm under z = 0, so the camera's points on the table top stay in front of it.
        self.table = scene.add_box(
            "/scene/table",
            color=TABLE_RGBA[:3],
            dimensions=(x1 - x0, y1 - y0, thickness),
            position=((x0 + x1) / 2, (y0 + y1) / 2, -thickness / 2 - 0.002),
        )
        self.cloud = scene.add_point_cloud(
            "/scene/points",
            points=np.zeros((1, 3), np.float32),
            colors=np.zeros((1, 3), np.uint8),
            point_size=point_size,
            point_shape="circle",
            point_shading="flat",
        )
        K = camera.K
        self.frustum = scene.add_camera_frustum(
            "/scene/camera",
            fov=2.0 * math.atan(camera.height / (2.0 * K[1, 1])),
            aspect=camera.width / camera.height,
            scale=0.12,
            thickness=0.004,
            color=FRUSTUM_COLOR,
        )
        self.arm = ArmView(server, URDF_PATH, root="/robot")
        server.initial_camera.position = VIEW_POSITION
        server.initial_camera.look_at = VIEW_LOOK_AT
        server.initial_camera.up = (0.0, 0.0, 1.0)

    def show_frame(self, frame: RGBDFrame, max_points: int | None = None) -> None:
        """Shows a frame's cloud (robot pixels left out; at most max_points, else the
        configured number), the frustum's pose and its image."""
        points, colors = world_cloud(frame, max_points or self.max_points)
        T = np.asarray(frame.T_world_from_camera)
        with self.server.atomic():
            self.cloud.points = points
            self.cloud.colors = colors
            self.frustum.position = T[:3, 3]
            self.frustum.wxyz = viser.transforms.SO3.from_matrix(T[:3, :3]).wxyz
            self.frustum.image = frame.rgb[::4, ::4]

    def show_arm(self, world: World) -> None:
        """Poses the drawn arm like the world's simulated MICO (nothing without one)."""
        body = world.robot_body
        if body is not None:
            self.arm.show(world.client, body)
