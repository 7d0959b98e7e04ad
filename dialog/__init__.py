"""Command parsing, the dialogue manager and speech recognition.

    from dialog import DialogManager
    manager = DialogManager(grounder, robot)   # a grounding.Grounder, a dialog.DialogRobot
    print(manager.start().say)
    print(manager.handle("pick up the red cup").say)

The names load on first use, so `dialog.errors` and `dialog.speech` stay free of torch.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

_EXPORTS = {
    "Action": "dialog.manager",
    "DialogConfig": "dialog.manager",
    "DialogManager": "dialog.manager",
    "Highlight": "dialog.manager",
    "State": "dialog.manager",
    "Turn": "dialog.manager",
    "Intent": "dialog.parse",
    "Utterance": "dialog.parse",
    "parse": "dialog.parse",
    "ActionResult": "dialog.protocols",
    "DialogGrounder": "dialog.protocols",
    "DialogRobot": "dialog.protocols",
}
__all__ = [
    "Action",
    "ActionResult",
    "DialogConfig",
    "DialogGrounder",
    "DialogManager",
    "DialogRobot",
    "Highlight",
    "Intent",
    "State",
    "Turn",
    "Utterance",
    "parse",
]

if TYPE_CHECKING:
    from dialog.manager import Action, DialogConfig, DialogManager, Highlight, State, Turn
    from dialog.parse import Intent, Utterance, parse
    from dialog.protocols import ActionResult, DialogGrounder, DialogRobot


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'dialog' has no attribute {name!r}")
    return getattr(importlib.import_module(_EXPORTS[name]), name)
