"""What joins the packages: camera frames from the simulated world for grounding, the simulated
arm as the dialogue's robot, one dialogue session over both, and the held-out evaluation.

    from app.bridge import session
    with session(seed=3) as s:                  # World + Robot + adapter + DialogManager
        print(s.manager.start().say)
        print(s.manager.handle("pick up the red cup").say)

The names load on first use, so that the command line reads `TORCH_THREADS` without torch.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

# The networks are small: one torch thread loads a 10-object scene in ~45 ms and answers in
# ~6 ms, while 2 threads on 2 busy cores took 10x longer (app/bench/grounding.py).
TORCH_THREADS = 1

_EXPORTS = {
    "render_seed": "app.bridge.frames",
    "to_frame": "app.bridge.frames",
    "SimDialogRobot": "app.bridge.robot_adapter",
    "DialogSession": "app.bridge.dialog_session",
    "is_object": "app.bridge.dialog_session",
    "session": "app.bridge.dialog_session",
    "truth_objects": "app.bridge.dialog_session",
}
__all__ = [
    "TORCH_THREADS",
    "DialogSession",
    "SimDialogRobot",
    "is_object",
    "render_seed",
    "session",
    "to_frame",
    "truth_objects",
]

if TYPE_CHECKING:
    from app.bridge.dialog_session import DialogSession, is_object, session, truth_objects
    from app.bridge.frames import render_seed, to_frame
    from app.bridge.robot_adapter import SimDialogRobot


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'app.bridge' has no attribute {name!r}")
    return getattr(importlib.import_module(_EXPORTS[name]), name)
