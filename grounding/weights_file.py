"""Torch files read safely. What a torch file must be is checked first without torch (a zip
archive whose pickle names nothing but tensors and plain data), so that a bad file is answered
at once (torch takes seconds to import); torch's own `weights_only` loading stays the guard."""

from __future__ import annotations

import pickle
import pickletools
import warnings
import zipfile
from pathlib import Path
from typing import Any

from grounding.errors import GroundingError

# The modules whose names the pickle of a file of tensors and plain data holds (torch's storage
# and tensor rebuilders, OrderedDict of a state dict, _codecs for bytes, builtins for sets).
PLAIN_MODULES = ("torch", "collections", "_codecs", "builtins")
NOT_TORCH = "it is not a torch file"
HOLDS_CODE = "it holds Python objects besides tensors and plain data, and those are refused"


def refusal(path: Path) -> str | None:
    """Why `path` cannot be a torch file of tensors and plain data, None when it may be: not a
    zip archive, or its pickle names a global of another module (a class of someone's code)."""
    if not zipfile.is_zipfile(path):
        return NOT_TORCH
    try:
        with zipfile.ZipFile(path) as archive:
            name = next((n for n in archive.namelist() if n.endswith("data.pkl")), None)
            data = archive.read(name) if name is not None else b""
        names = [arg for op, arg, _ in pickletools.genops(data) if op.name == "GLOBAL"]
    except (zipfile.BadZipFile, ValueError, OSError):
        return None  # damaged: torch words it
    if any(str(n).split(".")[0].split(" ")[0] not in PLAIN_MODULES for n in names):
        return HOLDS_CODE
    return None


def check_file(path: Path, what: str) -> None:
    """GroundingError of one line when `path` is a file that `refusal` refuses as a `what`."""
    why = refusal(path) if path.is_file() else None
    if why is not None:
        raise GroundingError(f"{path} is not a {what}: {why}.")


def check_weights(path: Path) -> None:
    """GroundingError of one line when the weights file `path` is missing or `refusal` refuses
    it."""
    if not path.is_file():
        raise GroundingError(f"weights file {path} is missing; run `make weights` to train it.")
    check_file(path, "refground weights file")


def load_state(path: Path, what: str = "refground weights file") -> Any:
    """torch.load(weights_only=True) of a file we wrote; GroundingError of one line of our own
    when it is refused: never torch's advice to load it with weights_only=False, which would
    let the file run code. torch's warnings about the file are silenced (stderr is for errors).
    What `refusal` finds is refused before torch loads (`check_file`)."""
    check_file(path, what)
    import torch  # seconds: only for a file that passed the checks above

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises several types for a corrupt or foreign file
        if isinstance(exc, OSError) and exc.strerror:
            why = exc.strerror.lower()
        elif isinstance(exc, pickle.UnpicklingError):
            why = HOLDS_CODE
        else:
            why = f"it is damaged ({type(exc).__name__})"
        raise GroundingError(f"{path} is not a {what}: {why}.") from None
