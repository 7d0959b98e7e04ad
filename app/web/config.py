"""What `refground view` (and the app) is asked to serve, checked before the viewer's modules
load (viser, the scene's meshes: seconds), so that bad input is answered at once."""

from __future__ import annotations

import errno
import socket
from dataclasses import dataclass

from app.errors import AppError
from sim.scene import SceneConfig


class ViewError(AppError):
    """Bad input to the viewer that the user can fix (port in use, bad host, ...)."""


@dataclass(frozen=True)
class ViewConfig:
    """The viewer's settings; the defaults serve scene 0 with 8 objects on 127.0.0.1:8080.

    port 0 lets the system pick a free port (tests); max_points bounds the cloud sent to the
    browser; point_size is in metres; stream_hz is how often joint states go out during a skill
    (per simulated second; the arm runs at wall-clock pace).
    """

    seed: int = 0
    objects: int = 8
    host: str = "127.0.0.1"
    port: int = 8080
    max_points: int = 80_000
    point_size: float = 0.005
    stream_hz: float = 25.0

    def __post_init__(self) -> None:
        SceneConfig(seed=self.seed, objects=self.objects)
        if isinstance(self.port, bool) or not isinstance(self.port, int):
            raise ViewError(f"port must be an integer from 0 to 65535, got {self.port!r}.")
        if not 0 <= self.port <= 65535:
            raise ViewError(f"port must be an integer from 0 to 65535, got {self.port}.")
        if not self.host:
            raise ViewError("host must be an address such as 127.0.0.1, got an empty string.")
        if not 1_000 <= self.max_points <= 1_000_000:
            raise ViewError(f"max_points must be from 1000 to 1000000, got {self.max_points}.")
        if not 0 < self.point_size <= 0.05:
            raise ViewError(f"point_size must be in (0, 0.05] metres, got {self.point_size}.")
        if not 1 <= self.stream_hz <= 60:
            raise ViewError(f"stream_hz must be from 1 to 60, got {self.stream_hz}.")


def check_port_free(host: str, port: int) -> None:
    """Raises ViewError unless (host, port) can be bound now (viser would quietly take the next)."""
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except OSError as exc:
        raise ViewError(
            f"cannot resolve host {host!r} ({exc}); use an address such as 127.0.0.1."
        ) from exc
    family, _, _, _, address = infos[0]
    with socket.socket(family, socket.SOCK_STREAM) as sock:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind(address)
        except OSError as exc:
            if exc.errno == errno.EADDRNOTAVAIL:
                raise ViewError(
                    f"cannot listen on {host}: it is not an address of this machine; use "
                    "127.0.0.1 (this machine only) or 0.0.0.0 (every network interface)."
                ) from exc
            raise ViewError(
                f"cannot listen on {host}:{port} ({exc.strerror}); choose a free port with --port."
            ) from exc
