"""The viser server as `refground view` and `refground app` both start it, and their wait.

with ExitStack() as undo:
    server = start_server("127.0.0.1", 8080, undo)   # stopped when `undo` unwinds
    wait_for_interrupt("view", "http://127.0.0.1:8080")
"""

from __future__ import annotations

import time
from contextlib import ExitStack

import viser

from app.web.config import ViewError


def start_server(host: str, port: int, undo: ExitStack) -> viser.ViserServer:
    """A viser server on host:port, stopped when `undo` unwinds; ViewError when the port was
    taken between `check_port_free` and now (viser would quietly take the next one)."""
    server = viser.ViserServer(host=host, port=port, verbose=False)
    undo.callback(server.stop)
    if port not in (0, server.get_port()):
        raise ViewError(f"port {port} was taken while starting; choose a free one with --port.")
    return server


def wait_for_interrupt(name: str, url: str) -> None:
    """Prints where to open `name` and sleeps until Ctrl+C."""
    print(f"refground {name}: open {url} in a browser (Ctrl+C stops).", flush=True)
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass
