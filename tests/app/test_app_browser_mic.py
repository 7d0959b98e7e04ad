"""`refground app` in headless Chromium with a virtual microphone: "Speak" clicked, the command
spoken into the microphone, the robot's spoken question (espeak-ng, into the same audio server)
never heard as the person's words, "yes" spoken, the object picked."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from playwright.sync_api import Page, expect

from dialog.speech.virtual_mic import VirtualMic

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]
SEED, OBJECTS = 0, 10  # scene 0: one red cup, three bowls
START_S, STEP_MS = 180.0, 60_000


def button(page: Page, name: str) -> Any:
    return page.get_by_role("button", name=name, exact=True)


def records(log: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in log.read_text().splitlines() if line.strip()]


class Voices:
    """Watches, from a thread of its own, when something plays into the audio server."""

    def __init__(self, virtual_mic: VirtualMic) -> None:
        self.times: list[float] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._watch, args=(virtual_mic,), daemon=True)
        self._thread.start()

    def _watch(self, virtual_mic: VirtualMic) -> None:
        while not self._stop.wait(0.05):
            if virtual_mic.playing():
                self.times.append(time.monotonic())

    def close(self) -> None:
        self._stop.set()
        self._thread.join()


def until_quiet(virtual_mic: VirtualMic, timeout: float = 20.0) -> None:
    """Waits until nothing plays into the audio server (the robot has finished speaking)."""
    deadline = time.monotonic() + timeout
    while virtual_mic.playing():
        assert time.monotonic() < deadline, "the robot went on speaking"
        time.sleep(0.1)


def speak_into(page: Page, virtual_mic: VirtualMic, text: str) -> float:
    """Clicks "Speak", says `text` into the microphone once it listens; how long after the
    sound ended the recording ended (the meter line went away)."""
    button(page, "Speak").click()
    listening = page.get_by_text("listening...")
    expect(listening).to_be_visible(timeout=10_000)
    virtual_mic.say(text, rate=150)
    ended = time.monotonic()
    expect(listening).to_be_hidden(timeout=10_000)
    return time.monotonic() - ended


def test_speak_the_command_then_yes_picks_the_red_cup(  # noqa: PLR0915
    virtual_mic: VirtualMic, open_page: Callable[[str], Page], tmp_path: Path
) -> None:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = int(sock.getsockname()[1])
    log, out = tmp_path / "dialog.jsonl", tmp_path / "stdout.txt"
    argv = [sys.executable, "-m", "app.cli", "app", "--seed", str(SEED), "--objects"]
    argv += [str(OBJECTS), "--port", str(port), "--log", str(log), "--asr", "pocketsphinx"]
    env = {**os.environ, "REFGROUND_SPEAK": "1"}  # its replies are spoken
    with out.open("wb") as sink:
        app = subprocess.Popen(argv, stdout=sink, stderr=subprocess.STDOUT, cwd=ROOT, env=env)
    try:
        url = f"http://127.0.0.1:{port}"
        deadline = time.monotonic() + START_S
        while f"open {url}" not in out.read_text(errors="replace"):
            assert app.poll() is None and time.monotonic() < deadline, out.read_text()
            time.sleep(0.2)
        page = open_page(url)
        expect(button(page, "Speak")).to_be_enabled(timeout=START_S * 1000)
        until_quiet(virtual_mic)  # the robot's greeting

        delay = speak_into(page, virtual_mic, "pick up the red cup")
        # Speak clicked again at once: it listens while the robot speaks its question into the
        # audio server the microphone hears; the question must never be taken as the answer.
        button(page, "Speak").click()
        listening = page.get_by_text("listening...")
        expect(listening).to_be_visible(timeout=10_000)
        listened = time.monotonic()
        voices = Voices(virtual_mic)
        deadline = time.monotonic() + 8.0
        while not voices.times:
            assert time.monotonic() < deadline, "the robot did not speak its question"
            time.sleep(0.05)
        until_quiet(virtual_mic)
        voices.close()
        assert voices.times[0] > listened
        expect(listening).to_be_visible()  # the robot's words did not end the recording
        asked = [r for r in records(log) if r.get("state") == "await_confirm"]
        assert asked and "red cup" in asked[-1]["say"], asked
        time.sleep(0.4)
        virtual_mic.say("yes", rate=150)
        expect(page.get_by_text("I picked up").first).to_be_visible(timeout=STEP_MS)

        users = [r for r in records(log) if "user" in r]
        assert users == [
            {"user": "pick up the red cup", "via": "speech"},
            {"user": "yes", "via": "speech"},
        ], users
        picked = [r for r in records(log) if (r.get("action") or {}).get("type") == "pick"]
        assert picked and picked[-1]["action"]["ok"], picked
        # Seen from the page: the app's own end (0.5 s of silence, test_app_speech.py) plus the
        # page's update and Playwright's polling, 1.4 s at a load of 8 on two cores.
        print(f"the page showed the end of the recording {delay:.2f} s after the words")
        assert delay <= 2.5, f"the recording ended {delay:.2f} s after the words"
    finally:
        app.send_signal(signal.SIGTERM)
        try:
            app.wait(30)
        except subprocess.TimeoutExpired:
            app.kill()
