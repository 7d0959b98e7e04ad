"""`refground app` driven like a person in headless Chromium: a real `refground app` process on a
free loopback port, Debian's Chromium through Playwright (nothing downloaded), the real grounder,
dialogue manager, speech recogniser and simulated arm behind it.

Screenshots go to test-artifacts/app/ (gitignored).
"""

from __future__ import annotations

import io
import json
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image
from playwright.sync_api import Browser, Page, expect, sync_playwright
from scipy import ndimage

from app.bench.screenshot import CHROMIUM, CHROMIUM_ARGS, dismiss_notifications
from sim import SceneConfig, World

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]
ARTIFACTS = ROOT / "test-artifacts" / "app"
SEED, OBJECTS = 0, 10  # scene 0: one red cup, three bowls (red, gray, black)
COMMAND = "pick up the red cup"
AMBIGUOUS = "pick up the bowl"
START_S = 180.0  # models and scene on two busy cores
STEP_MS = 60_000


@dataclass(frozen=True)
class AppProcess:
    url: str
    log: Path
    process: subprocess.Popen[bytes]

    def records(self) -> list[dict[str, Any]]:
        return [json.loads(line) for line in self.log.read_text().splitlines() if line.strip()]


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


@pytest.fixture(scope="module")
def app_process(tmp_path_factory: pytest.TempPathFactory) -> Iterator[AppProcess]:
    """`refground app` on a free port, logging to a file; SIGTERM at the end."""
    tmp = tmp_path_factory.mktemp("app")
    port, log, out = _free_port(), tmp / "dialog.jsonl", tmp / "stdout.txt"
    exe = Path(sys.executable).with_name("refground")
    argv = [str(exe)] if exe.is_file() else [sys.executable, "-m", "app.cli"]
    argv += ["app", "--seed", str(SEED), "--objects", str(OBJECTS), "--port", str(port)]
    argv += ["--log", str(log), "--asr", "pocketsphinx", "--quiet"]
    with out.open("wb") as sink:
        process = subprocess.Popen(argv, stdout=sink, stderr=subprocess.STDOUT, cwd=ROOT)
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + START_S
    while f"open {url}" not in out.read_text(errors="replace"):
        if process.poll() is not None or time.monotonic() > deadline:
            process.kill()
            pytest.fail(f"refground app did not start:\n{out.read_text(errors='replace')}")
        time.sleep(0.2)
    yield AppProcess(url, log, process)
    process.send_signal(signal.SIGTERM)
    try:
        process.wait(30)
    except subprocess.TimeoutExpired:
        process.kill()
        pytest.fail("refground app did not stop on SIGTERM within 30 s")


@pytest.fixture(scope="module")
def browser() -> Iterator[Browser]:
    assert CHROMIUM.is_file(), f"{CHROMIUM} is missing: `make install` installs Debian's chromium"
    with sync_playwright() as playwright:
        chromium = playwright.chromium.launch(
            executable_path=str(CHROMIUM), headless=True, args=[*CHROMIUM_ARGS, "--disable-gpu"]
        )
        yield chromium
        chromium.close()


@pytest.fixture
def tab(browser: Browser, app_process: AppProcess) -> Iterator[Callable[[], Page]]:
    """Opens the app in a new browser window (its own context), ready to take a command."""
    contexts = []

    def open_tab() -> Page:
        context = browser.new_context(viewport={"width": 1280, "height": 800})
        contexts.append(context)
        page = context.new_page()
        page.goto(app_process.url)
        expect(button(page, "Send")).to_be_enabled(timeout=START_S * 1000)
        # On two cores shared with other jobs (load 8-11) the toast's close button took over
        # 15 s to answer in four of one run's seven tabs; a minute, as any step is given.
        dismiss_notifications(page, timeout=STEP_MS / 1000)
        return page

    yield open_tab
    for context in contexts:
        context.close()


def button(page: Page, name: str) -> Any:
    return page.get_by_role("button", name=name, exact=True)


def send(page: Page, text: str, enter: bool = False) -> None:
    field = page.get_by_role("textbox").first
    field.fill(text)
    if enter:
        field.press("Enter")
    else:
        page.wait_for_timeout(150)  # viser sends the field's value at most every 50 ms
        button(page, "Send").click()


def new_scene(page: Page, app_process: AppProcess, seed: int) -> None:
    """Builds scene `seed` from the page and waits until the robot has looked at it."""
    before = sum("I see a new scene" in r.get("say", "") for r in app_process.records())
    seed_field = page.get_by_role("textbox").nth(1)
    seed_field.fill(str(seed))
    page.wait_for_timeout(150)
    button(page, "New scene").click()
    deadline = time.monotonic() + STEP_MS / 1000
    while sum("I see a new scene" in r.get("say", "") for r in app_process.records()) == before:
        assert time.monotonic() < deadline, "New scene did not finish"
        time.sleep(0.2)
    expect(page.get_by_text("waiting for your command")).to_be_visible(timeout=STEP_MS)


def questions(app_process: AppProcess) -> list[dict[str, Any]]:
    """The robot's turns that asked a yes/no question, in order."""
    return [r for r in app_process.records() if r.get("state") == "await_confirm"]


def shot(page: Page, name: str) -> np.ndarray:
    """Saves a screenshot as a test artifact; the RGB pixels (H, W, 3)."""
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    png = page.screenshot(path=str(ARTIFACTS / name))
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)


def highlight_centre(page: Page, name: str) -> np.ndarray:
    """The mean (x, y) of the highlight-coloured pixels the 3D view draws (left of the panel)."""
    deadline = time.monotonic() + 20
    while True:
        pixels = shot(page, name)
        panel_left = int(button(page, "Send").bounding_box()["x"]) - 20
        view = pixels[:, :panel_left]
        cyan = (view[..., 0] < 170) & (view[..., 1] > 180) & (view[..., 2] > 200)
        cyan &= view[..., 2] - view[..., 0] > 60
        ys, xs = np.nonzero(cyan)
        if len(xs) > 150:
            return np.array([xs.mean(), ys.mean()])
        assert time.monotonic() < deadline, f"no highlight box drawn in the 3D view ({name})"
        page.wait_for_timeout(500)


def test_typed_command_question_yes_lifts_the_object(
    tab: Callable[[], Page], app_process: AppProcess
) -> None:
    page = tab()
    assert "viser" in page.title().lower()
    send(page, COMMAND)
    expect(button(page, "Yes")).to_be_enabled(timeout=STEP_MS)
    expect(page.get_by_text("waiting for your yes or no")).to_be_visible()
    highlight_centre(page, "question.png")
    asked = questions(app_process)
    assert asked and asked[-1]["say"].startswith("Do you mean") and asked[-1]["highlight"]
    expect(page.get_by_text(asked[-1]["say"]).first).to_be_visible()

    button(page, "Yes").click()
    expect(page.get_by_text("picking it up")).to_be_visible(timeout=STEP_MS)
    send(page, AMBIGUOUS, enter=True)  # while the arm moves: refused politely, not interleaved
    expect(page.get_by_text("One moment").first).to_be_visible(timeout=STEP_MS)
    expect(page.get_by_text("I picked up").first).to_be_visible(timeout=STEP_MS)
    shot(page, "picked.png")

    records = app_process.records()
    users = [r for r in records if "user" in r]
    assert {"user": COMMAND, "via": "text"} in users and {"user": "yes", "via": "button"} in users
    refused = next(i for i, r in enumerate(records) if r.get("user") == AMBIGUOUS)
    said = [r.get("say", "") for r in records[refused + 1 : refused + 3]]
    assert any(line.startswith("One moment") for line in said), said  # said, not acted on
    assert not any(AMBIGUOUS.split()[-1] in r.get("say", "") for r in records[refused:])
    picked = [r for r in records if (r.get("action") or {}).get("type") == "pick"]
    assert picked and picked[-1]["action"]["ok"], picked
    held = picked[-1]["action"]["object_id"]
    assert picked[-1]["holding"] == held
    with World(SceneConfig(seed=SEED, objects=OBJECTS)) as world:
        spec = next(s for s in world.specs if s.id == held)
        z_before = world.object_position(held)[2]
    assert (spec.color, spec.category) == ("red", "cup")
    expect(page.get_by_text("Holding: the red cup").first).to_be_visible()

    new_scene(page, app_process, SEED + 1)  # the log ends the old scene with where things are
    assert {"user": f"new scene {SEED + 1}", "via": "button"} in app_process.records()
    final = [r for r in app_process.records() if "final" in r][-1]["final"]
    z_after = next(o["position"][2] for o in final if o["id"] == held)
    assert z_after > z_before + 0.05, (z_before, z_after)


def test_no_moves_the_highlight_to_another_object(
    tab: Callable[[], Page], app_process: AppProcess
) -> None:
    page = tab()
    new_scene(page, app_process, SEED)
    send(page, AMBIGUOUS)
    expect(button(page, "Yes")).to_be_enabled(timeout=STEP_MS)
    first = highlight_centre(page, "first-guess.png")
    asked = len(questions(app_process))
    button(page, "No").click()
    deadline = time.monotonic() + STEP_MS / 1000
    while len(turns := questions(app_process)) == asked:
        assert time.monotonic() < deadline, "no second question after No"
        time.sleep(0.2)
    expect(button(page, "Yes")).to_be_enabled(timeout=STEP_MS)
    second = highlight_centre(page, "second-guess.png")
    assert turns[-1]["highlight"]["box"] != turns[-2]["highlight"]["box"]
    assert np.linalg.norm(second - first) > 15, (first, second)
    assert {"user": "no", "via": "button"} in app_process.records()


def test_a_typo_is_read_as_meant_and_the_reading_is_shown(
    tab: Callable[[], Page], app_process: AppProcess
) -> None:
    page = tab()
    new_scene(page, app_process, SEED)
    send(page, "pick up the red cpu")
    expect(button(page, "Yes")).to_be_enabled(timeout=STEP_MS)
    expect(page.get_by_text('I read "cpu" as "cup".').first).to_be_visible()
    assert "red cup" in questions(app_process)[-1]["say"]
    send(page, "cancel")  # leaves the scene as it was for the tests after this one
    expect(page.get_by_text("waiting for your command")).to_be_visible(timeout=STEP_MS)


def upload(page: Page, path: Path) -> None:
    with page.expect_file_chooser() as chooser:
        button(page, "Upload audio").click()
    chooser.value.set_files(str(path))


def test_uploaded_wav_is_heard_and_asked_about(
    tab: Callable[[], Page], app_process: AppProcess, tmp_path: Path
) -> None:
    espeak, sox = shutil.which("espeak-ng"), shutil.which("sox")
    assert espeak and sox, "espeak-ng and sox are in `make install`'s apt list"
    raw, wav = tmp_path / "raw.wav", tmp_path / "command.wav"
    subprocess.run([espeak, "-v", "en-us", "-s", "150", "-w", str(raw), COMMAND], check=True)
    subprocess.run(
        [sox, "-D", str(raw), "-r", "16000", "-c", "1", "-b", "16", str(wav)], check=True
    )
    page = tab()
    expect(button(page, "Speak")).to_be_disabled()  # no microphone on these machines
    expect(page.get_by_text("Speak is off:")).to_be_visible()
    notes = tmp_path / "notes.wav"
    notes.write_text("not audio at all")
    upload(page, notes)
    expect(page.get_by_text("Sorry: notes.wav is not a WAV file").first).to_be_visible(
        timeout=STEP_MS
    )
    upload(page, wav)
    expect(page.get_by_text(COMMAND).last).to_be_visible(timeout=STEP_MS)
    expect(page.get_by_text("(spoken)").first).to_be_visible()
    expect(button(page, "Yes")).to_be_enabled(timeout=STEP_MS)
    shot(page, "spoken.png")
    assert {"user": COMMAND, "via": "speech"} in app_process.records()


def test_two_tabs_see_the_same_highlight(tab: Callable[[], Page], app_process: AppProcess) -> None:
    one, two = tab(), tab()
    new_scene(one, app_process, SEED)
    send(one, "blorp")  # nonsense: a written apology, and the page goes on
    expect(one.get_by_text("Sorry, I did not understand").first).to_be_visible(timeout=STEP_MS)
    send(one, COMMAND)
    for page in (one, two):
        expect(button(page, "Yes")).to_be_enabled(timeout=STEP_MS)
    a, b = highlight_centre(one, "tab-one.png"), highlight_centre(two, "tab-two.png")
    # The same box in both tabs: its drawn pixels may differ by a few frames of the arm moving
    # over it on a loaded machine (13 px seen), objects' boxes are further apart than 25 px.
    assert np.linalg.norm(a - b) < 25, (a, b)
    two.context.close()  # a browser going away leaves the server running
    one.wait_for_timeout(500)
    assert app_process.process.poll() is None
    expect(button(one, "Yes")).to_be_enabled()


# --- issue 31: a set highlighted at once, a taught name beside its object -------------------------

SET_COMMAND = "pick up all the bowls"  # scene 0 (10 objects) has three
NAMING, UNNAMING, NAME = "this is my cup", "that is not my cup", "my cup"


def highlight_boxes(page: Page, name: str, at_least: int) -> int:
    """How many separate highlight-coloured boxes the 3D view draws (waits for `at_least`)."""
    from scipy import ndimage

    deadline = time.monotonic() + 20
    while True:
        pixels = shot(page, name)
        panel_left = int(button(page, "Send").bounding_box()["x"]) - 20
        view = pixels[:, :panel_left]
        cyan = (view[..., 0] < 170) & (view[..., 1] > 180) & (view[..., 2] > 200)
        cyan &= view[..., 2] - view[..., 0] > 60
        # A box's edges are one outline once closed up (a few pixels hidden by the cloud).
        parts, n = ndimage.label(ndimage.binary_closing(cyan, np.ones((5, 5)), iterations=2))
        sizes = ndimage.sum(cyan, parts, range(1, n + 1)) if n else np.zeros(0)
        found = int((sizes > 60).sum())
        if found >= at_least:
            return found
        assert time.monotonic() < deadline, f"{found} highlight boxes in the 3D view ({name})"
        page.wait_for_timeout(500)


def label_pixels(view: np.ndarray) -> np.ndarray:
    """(H, W) where a label's light background is: near white, not the page's pure white."""
    light = (view.min(axis=2) >= 215) & (view.max(axis=2) - view.min(axis=2) <= 25)
    return light & (view.min(axis=2) <= 252)


def wait_for_record(app_process: AppProcess, after: int, test: Callable[[dict], bool]) -> dict:
    """The first robot turn after the first `after` records that passes `test`."""
    deadline = time.monotonic() + STEP_MS / 1000
    while True:
        for record in app_process.records()[after:]:
            if "say" in record and test(record):
                return record
        assert time.monotonic() < deadline, f"no such turn in {app_process.records()[after:]}"
        time.sleep(0.2)


def test_a_set_is_highlighted_all_at_once(tab: Callable[[], Page], app_process: AppProcess) -> None:
    page = tab()
    new_scene(page, app_process, SEED)
    before = len(app_process.records())
    send(page, SET_COMMAND)
    turn = wait_for_record(app_process, before, lambda r: bool(r.get("highlights")))
    assert turn["state"] == "await_confirm" and len(turn["highlights"]) == 3, turn
    assert turn["say"].startswith("Do you mean these three"), turn["say"]
    expect(button(page, "Yes")).to_be_enabled(timeout=STEP_MS)
    assert highlight_boxes(page, "set.png", at_least=2) >= 2
    expect(page.get_by_text("Set of 3").first).to_be_visible()
    button(page, "No").click()  # perhaps one is missing: the next likeliest is added
    expect(page.get_by_text("Then perhaps I missed one").first).to_be_visible(timeout=STEP_MS)
    expect(page.get_by_text("Set of 4").first).to_be_visible(timeout=STEP_MS)
    expect(button(page, "No")).to_be_enabled(timeout=STEP_MS)
    button(page, "No").click()  # "Which of them do you mean?": the set as it was, still asked
    expect(page.get_by_text("Which of them do you mean").first).to_be_visible(timeout=STEP_MS)


def test_a_taught_name_is_shown_beside_its_object(
    tab: Callable[[], Page], app_process: AppProcess
) -> None:
    page = tab()
    new_scene(page, app_process, SEED)
    page.wait_for_timeout(1500)
    plain = shot(page, "unnamed-before.png")  # the arm at home, nothing highlighted or named
    send(page, COMMAND)
    expect(button(page, "Yes")).to_be_enabled(timeout=STEP_MS)
    x, y = (int(v) for v in highlight_centre(page, "name-asked.png"))
    before = len(app_process.records())
    send(page, NAMING)  # names the highlighted red cup
    taught = wait_for_record(app_process, before, lambda r: NAME in r.get("names", {}))
    with World(SceneConfig(seed=SEED, objects=OBJECTS)) as world:
        spec = next(s for s in world.specs if s.id == taught["names"][NAME])
    assert (spec.color, spec.category) == ("red", "cup")
    shown = page.get_by_text(f"{NAME} (the red cup)")
    expect(shown.first).to_be_visible(timeout=STEP_MS)
    shot(page, "named-asked.png")
    # The view as it was before the question, now with the name's label.
    send(page, "cancel")
    expect(page.get_by_text("waiting for your command").first).to_be_visible(timeout=STEP_MS)
    expect(shown.first).to_be_visible()  # a name outlives the question it was taught in
    page.wait_for_timeout(3000)  # the arm back home at the simulation's pace
    named = shot(page, "named.png")
    before = len(app_process.records())
    send(page, UNNAMING)  # taken back: the label goes
    wait_for_record(app_process, before, lambda r: NAME not in r.get("names", {}))
    expect(shown).to_have_count(0, timeout=STEP_MS)
    page.wait_for_timeout(1500)
    unnamed = shot(page, "unnamed.png")
    # The same view (the arm at home, nothing highlighted) with and without the label.
    panel_left = int(button(page, "Send").bounding_box()["x"]) - 20
    near = (slice(max(y - 100, 0), y + 100), slice(max(x - 150, 0), min(x + 250, panel_left)))
    # A label's light background beside the cup: the largest patch that is there only with the
    # name (a re-sent cloud moves a few light points of the white bottle, scattered).
    patches, n = ndimage.label(label_pixels(named[near]) & ~label_pixels(unnamed[near]))
    assert n > 0, "no label appeared"
    sizes = ndimage.sum_labels(np.ones_like(patches), patches, range(1, n + 1))
    appeared = patches == 1 + int(np.argmax(sizes))
    assert appeared.sum() > 150, appeared.sum()
    ys, xs = np.nonzero(appeared)
    assert np.ptp(xs) < 200 and np.ptp(ys) < 45, (np.ptp(xs), np.ptp(ys))
    assert (label_pixels(plain[near]) & appeared).sum() < 0.3 * appeared.sum()
