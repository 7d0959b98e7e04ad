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
    `make test` installs PulseAudio (the Makefile's apt list), so a daemon that cannot start is
    a failure with its reason, never a skip that would hide a missing install step."""
    rate, channels = getattr(request, "param", (48_000, 2))
    try:
        vm = VirtualMic(rate, channels).start()
    except SpeechError as exc:
        pytest.fail(f"PulseAudio cannot start here (make install installs it): {exc}")
    yield vm
    vm.stop()
