"""The app's control panel: every widget and how it is updated (the app decides what happens).

Controls are named as in CONTRACT.md: a text field "Command" with a "Send" button (inside a form,
so Enter sends too), "Yes" and "No" (enabled only while a question is pending), "Speak"
(click or hold to talk; disabled with the reason shown when there is no microphone or engine),
"Upload audio" (a WAV file), and "New scene" with its "Seed". Then the status line, the names
people taught ("my mug: the red cup", once there are any), a progress bar while something loads
or the arm moves, the transcript, the camera image with the candidates' boxes and the
relevancy-clustering plot of the last query.
"""

from __future__ import annotations

import html
import re
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import viser

TRANSCRIPT_LINES = 12  # newest lines shown; the log keeps every one
NO_CANDIDATE = "Candidate: none"
_MARKDOWN_SPECIAL = re.compile(r"([\\`*_{}\[\]()#+\-.!|~>])")


def escape(text: str) -> str:
    """Text as literal markdown: HTML and markdown's special characters escaped."""
    return _MARKDOWN_SPECIAL.sub(r"\\\1", html.escape(text, quote=False))


@dataclass(frozen=True)
class Line:
    """One transcript line: who ("You" or "Robot"), what, and how it came (text/speech/button)."""

    who: str
    text: str
    via: str = "text"

    def markdown(self) -> str:
        tag = {"speech": " *(spoken)*", "button": " *(button)*"}.get(self.via, "")
        return f"**{self.who}**{tag}: {escape(self.text)}"


def reading_line(read_as: Mapping[str, str]) -> Line:
    """The transcript line that says how the words were read: 'I read "cpu" as "cup".'"""
    said = ", ".join(f'"{typed}" as "{meant}"' for typed, meant in read_as.items())
    return Line("Robot", f"I read {said}.")


class Panel:
    """The widgets of one server's panel, shared by every browser tab."""

    def __init__(self, server: viser.ViserServer, seed: int) -> None:
        gui = server.gui
        self.server = server
        gui.configure_theme(control_width="large", show_share_button=False)
        gui.add_markdown(
            "**refground**: say or type what to pick up (*pick up the red cup*), "
            "then answer the robot's question."
        )
        self.status = gui.add_markdown("**Holding:** nothing · **Doing:** starting")
        self.names = gui.add_markdown("", visible=False)
        self.progress = gui.add_progress_bar(100.0, animated=True, visible=True)
        with gui.add_form(None) as self.form:
            self.command = gui.add_text("Command", "", hint="e.g. pick up the red cup; Enter sends")
            self.send = gui.add_button("Send", icon=viser.Icon.SEND, disabled=True)
        self.yes = gui.add_button("Yes", icon=viser.Icon.CHECK, color="green", disabled=True)
        self.no = gui.add_button("No", icon=viser.Icon.X, color="red", disabled=True)
        self.speak = gui.add_button(
            "Speak",
            icon=viser.Icon.MICROPHONE,
            disabled=True,
            hint="click, then speak (or hold while you speak)",
        )
        self.speak_note = gui.add_markdown("")
        self.upload = gui.add_upload_button(
            "Upload audio",
            icon=viser.Icon.UPLOAD,
            mime_type="audio/wav,audio/x-wav,.wav",
            hint="a WAV file, recognised as if spoken",
            disabled=True,
        )
        self.seed = gui.add_number("Seed", initial_value=seed, min=0, step=1)
        self.new_scene = gui.add_button("New scene", icon=viser.Icon.REFRESH, disabled=True)
        with gui.add_folder("Transcript"):
            self.transcript = gui.add_markdown("")
        with gui.add_folder("Camera"):
            self.candidate = gui.add_markdown(NO_CANDIDATE)
            self.camera = gui.add_image(np.zeros((48, 64, 3), np.uint8), format="jpeg")
        with gui.add_folder("Relevancy clustering"):
            self.plot_note = gui.add_markdown("No query yet.")
            self.plot = gui.add_image(np.zeros((55, 70, 3), np.uint8), format="png", visible=False)
        self.lines: list[Line] = []

    def set_status(self, holding: str, doing: str) -> None:
        """The status line: what the robot holds and what it is doing."""
        self.status.content = f"**Holding:** {escape(holding)} · **Doing:** {escape(doing)}"

    def set_names(self, names: dict[str, str]) -> None:
        """The line of taught names and what each names ({"my mug": "the red cup"}), hidden
        while there are none."""
        shown = ", ".join(f"{escape(n)} ({escape(what)})" for n, what in names.items())
        self.names.content = f"**Names:** {shown}" if names else ""
        self.names.visible = bool(names)

    def set_ready(self, ready: bool, pending: bool) -> None:
        """Enables the inputs once the models are loaded; Yes/No only while a question is open."""
        self.send.disabled = self.new_scene.disabled = not ready
        self.yes.disabled = self.no.disabled = not (ready and pending)

    def set_busy(self, busy: bool) -> None:
        """Shows the progress bar while something loads, thinks or moves."""
        self.progress.visible = busy

    def set_speech(self, available: bool, reason: str, can_transcribe: bool) -> None:
        """Enables "Speak" or disables it with the reason written under it (and "Upload audio"
        when there is no recogniser at all)."""
        self.speak.disabled = not available
        self.upload.disabled = not can_transcribe
        self.speak_note.content = "" if available else f"*Speak is off: {escape(reason)}.*"

    def set_listening(self, meter: str | None) -> None:
        """The line under "Speak" while it records ("listening..." and a level meter), or
        nothing (None)."""
        self.speak_note.content = "" if meter is None else f"*{escape(meter)}*"

    def add_line(self, line: Line) -> None:
        """Appends a transcript line (the panel shows the newest TRANSCRIPT_LINES)."""
        self.lines.append(line)
        shown = self.lines[-TRANSCRIPT_LINES:]
        self.transcript.content = "  \n".join(s.markdown() for s in shown)

    def set_candidate(self, caption: str | None, relevant: int = 0, members: bool = False) -> None:
        """The line under the camera image naming the highlighted candidate (`members`: the
        `relevant` candidates of a set, shown all at once, their captions in `caption`)."""
        if caption is None:
            self.candidate.content = NO_CANDIDATE
            return
        if members:
            self.candidate.content = f"Set of {relevant}: **{escape(caption or 'objects')}**"
            return
        more = f" ({relevant - 1} other relevant)" if relevant > 1 else ""
        self.candidate.content = f"Candidate: **{escape(caption or 'object')}**{more}"

    def show_camera(self, image: np.ndarray) -> None:
        """The camera image (H, W, 3) uint8 with the candidates' boxes drawn."""
        self.camera.image = image

    def show_plot(self, image: np.ndarray | None, note: str) -> None:
        """The relevancy-clustering plot (H, W, 3|4) uint8, or None to hide it, and a note."""
        self.plot_note.content = escape(note)
        if image is not None:
            self.plot.image = image
        self.plot.visible = image is not None
