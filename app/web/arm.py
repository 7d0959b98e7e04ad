"""The arm in the browser: the MICO's URDF drawn by viser, posed from the pybullet simulation.

pybullet and the URDF share joint names, so a joint state read from the simulated body maps
straight onto yourdfpy's actuated joints; the base pose goes to the parent frame `/robot`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pybullet as p
import viser
from viser.extras import ViserUrdf


class ArmView:
    """Owns the scene nodes under `root` that draw one URDF; `show` poses them from a body."""

    def __init__(self, server: viser.ViserServer, urdf_path: Path, root: str = "/robot") -> None:
        self._base = server.scene.add_frame(root, show_axes=False)
        self._urdf = ViserUrdf(server, urdf_path, root_node_name=root)
        self._names = self._urdf.get_actuated_joint_names()
        self._source: tuple[int, int] | None = None
        self._indices: list[int] = []

    @property
    def visible(self) -> bool:
        return bool(self._base.visible)

    @visible.setter
    def visible(self, value: bool) -> None:
        self._base.visible = value

    def show(self, client_id: int, body: int) -> np.ndarray:
        """Poses the drawn arm like pybullet body `body`; returns its joint angles (J,) rad."""
        if self._source != (client_id, body):
            by_name = {
                p.getJointInfo(body, j, physicsClientId=client_id)[1].decode(): j
                for j in range(p.getNumJoints(body, physicsClientId=client_id))
            }
            self._indices = [by_name[name] for name in self._names]
            self._source = (client_id, body)
        states = p.getJointStates(body, self._indices, physicsClientId=client_id)
        q = np.array([s[0] for s in states], dtype=np.float64)
        position, xyzw = p.getBasePositionAndOrientation(body, physicsClientId=client_id)
        self._base.position = np.asarray(position)
        self._base.wxyz = np.array([xyzw[3], xyzw[0], xyzw[1], xyzw[2]])
        self._urdf.update_cfg(q)
        return q
