"""Fixtures for every test folder: a virtual microphone on a real audio stack."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from dialog.speech import SpeechError
from dialog.speech.virtual_mic import VirtualMic


@pytest.fixture
def virtual_mic(request: pytest.FixtureRequest) -> Iterator[VirtualMic]:
    """A PulseAudio daemon of this test's own whose default source hears what `play` plays
    (rate and channels from the test's param, else 48 kHz stereo); stopped after the test.
    The test is skipped, with the reason, only where PulseAudio cannot start."""
    rate, channels = getattr(request, "param", (48_000, 2))
    try:
        vm = VirtualMic(rate, channels).start()
    except SpeechError as exc:
        pytest.skip(f"PulseAudio cannot start here: {exc}")
    yield vm
    vm.stop()
