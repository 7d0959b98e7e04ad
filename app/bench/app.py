"""The app's latency as a person sees it, measured inside headless Chromium.

    refground bench --suite app            # 5 scenes of 10 objects
    python -m app.bench.app --scenes 3

Per scene: the app shows scene `seed` (10 objects); the command is "pick up the <colour>
<category>" for an object the gripper can take whose colour and category no other object of
the scene shares. In the page, a click listener stamps the "Send" click and a MutationObserver
stamps (browser clock, `performance.now()`) the first moment the panel names a candidate: the
panel's "Candidate:" line, the 3D box and its label, and the boxed camera image go out in one
atomic viser update, so that moment is when the highlight reaches the page. Then when "Yes"
becomes clickable (the question, asked once the arm points), and, after clicking "Yes", when the
robot's report of the pick appears (the arm's motion streamed at the simulation's own pace).
Floors: Send to highlight <= 1 s; a pick shown to completion <= 10 s.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import statistics
from collections import Counter
from dataclasses import dataclass

from playwright.sync_api import Page
from playwright.sync_api import TimeoutError as PlaywrightTimeout

from app.bench.screenshot import chromium_page, dismiss_notifications
from app.ui.app import AppConfig, RobotApp
from app.ui.panel import NO_CANDIDATE
from sim import ObjectSpec

HIGHLIGHT_FLOOR_S, PICK_FLOOR_S = 1.0, 10.0
OBJECTS = 10
GRASPABLE = ("cup", "mug", "bottle", "can", "block", "box")
TIMEOUT_MS = 60_000

# Stamps, in the page's clock, a click on the button named `button` and the first moment after
# it that each watch holds: {"pattern": regex} matches the page's text more often than it did
# before the click, or {"enabled": button name} is enabled.
_WATCH = """([button, watches]) => {
  const named = (name) => [...document.querySelectorAll("button")]
    .find((b) => b.textContent.trim() === name);
  const w = (window.__bench = { t0: null, hits: {} });
  named(button).addEventListener("click", () => { w.t0 = performance.now(); },
                                 { once: true, capture: true });
  const tests = Object.entries(watches).map(([key, spec]) => {
    if (spec.enabled) return [key, () => !named(spec.enabled).disabled];
    const re = new RegExp(spec.pattern, "g");
    const count = () => (document.body.innerText.match(re) || []).length;
    const before = count();
    return [key, () => count() > before];
  });
  const observer = new MutationObserver(() => {
    if (w.t0 === null) return;
    for (const [key, holds] of tests) {
      if (!(key in w.hits) && holds()) w.hits[key] = (performance.now() - w.t0) / 1000;
    }
    if (Object.keys(w.hits).length === tests.length) observer.disconnect();
  });
  observer.observe(document.body,
                   { subtree: true, childList: true, characterData: true, attributes: true });
}"""


@dataclass(frozen=True)
class AppTrial:
    """One scene: the command, Send to highlight and to question (s), Yes to the pick's report
    (s) and the simulated seconds the arm moved meanwhile (the least it can take at the
    simulation's pace), whether the pick succeeded and what the robot said."""

    seed: int
    command: str
    highlight_s: float
    question_s: float
    pick_s: float
    pick_sim_s: float
    picked: bool
    said: str


def command_for(specs: list[ObjectSpec]) -> str | None:
    """ "pick up the <colour> <category>" for the first graspable object unique by both."""
    names = Counter((s.color, s.category) for s in specs)
    for spec in specs:
        if spec.category in GRASPABLE and names[(spec.color, spec.category)] == 1:
            return f"pick up the {spec.color} {spec.category}"
    return None


def _timed(page: Page, button: str, **watches: dict[str, str]) -> dict[str, float]:
    """Seconds (browser clock) from clicking `button` to each watched change; NaN for a change
    that did not come within TIMEOUT_MS."""
    page.evaluate(_WATCH, [button, watches])
    page.get_by_role("button", name=button).click()
    with contextlib.suppress(PlaywrightTimeout):
        page.wait_for_function(
            f"Object.keys(window.__bench.hits).length === {len(watches)}", timeout=TIMEOUT_MS
        )
    hits = page.evaluate("window.__bench.hits")
    return {key: float(hits.get(key, math.nan)) for key in watches}


def _trial(app: RobotApp, page: Page, seed: int) -> AppTrial | None:
    command = command_for(list(app.world.specs))
    if command is None:
        return None
    page.get_by_text(NO_CANDIDATE).wait_for(timeout=TIMEOUT_MS)
    page.get_by_role("textbox").first.fill(command)
    page.wait_for_timeout(200)  # the field's value reaches the server (viser throttles 50 ms)
    asked = _timed(
        page, "Send", highlight={"pattern": r"Candidate: (?!none)"}, question={"enabled": "Yes"}
    )
    app.wait_idle(TIMEOUT_MS / 1000)
    pick = pick_sim = math.nan
    if app.pending:
        moved = app.sim_seconds
        done = _timed(page, "Yes", report={"pattern": r"I picked up|I could not grasp"})
        pick, pick_sim = done["report"], app.sim_seconds - moved
        app.wait_idle(TIMEOUT_MS / 1000)
    said = app.panel.lines[-1].text if app.panel.lines else ""
    picked = app.holding is not None
    return AppTrial(
        seed, command, asked["highlight"], asked["question"], pick, pick_sim, picked, said
    )


def bench_app(scenes: int = 5, first_seed: int = 0) -> list[AppTrial]:
    """Runs one trial per scene first_seed, first_seed + 1, ... in one app and one page."""
    trials: list[AppTrial] = []
    cfg = AppConfig(seed=first_seed, objects=OBJECTS, port=0, asr="none", speak=False)
    with RobotApp(cfg) as app, chromium_page(app.url) as page:
        app.wait_ready(180)
        page.get_by_text("What should I pick up?").first.wait_for(timeout=TIMEOUT_MS)
        dismiss_notifications(page)
        for seed in range(first_seed, first_seed + scenes):
            if seed != first_seed:
                future = app.new_scene(seed)
                if future is not None:
                    future.result(TIMEOUT_MS / 1000)
                app.wait_idle(TIMEOUT_MS / 1000)
            trial = _trial(app, page, seed)
            if trial is not None:
                trials.append(trial)
    return trials


def format_trials(trials: list[AppTrial]) -> str:
    """The table and the floors."""
    rows = [f"{'seed':>4}  {'send->highlight':>15}  {'send->question':>14}  {'yes->picked':>11}  "
            f"{'(simulated)':>11}  command"]  # fmt: skip
    for t in trials:
        rows.append(
            f"{t.seed:>4}  {t.highlight_s * 1000:>12.0f} ms  {t.question_s:>12.2f} s  "
            f"{t.pick_s:>9.2f} s  {t.pick_sim_s:>9.2f} s  {t.command} -> {t.said}"
        )
    if trials:
        worst_highlight = max(t.highlight_s for t in trials)
        picks = [t.pick_s for t in trials if t.picked]
        worst_pick = max(picks) if picks else float("nan")
        rows.append(
            f"send->highlight: median {statistics.median(t.highlight_s for t in trials) * 1000:.0f}"
            f" ms, max {worst_highlight * 1000:.0f} ms (floor {HIGHLIGHT_FLOOR_S * 1000:.0f} ms: "
            f"{'met' if worst_highlight <= HIGHLIGHT_FLOOR_S else 'NOT met'})"
        )
        rows.append(
            f"picks shown to completion: {len(picks)}/{len(trials)}, slowest {worst_pick:.2f} s "
            f"(floor {PICK_FLOOR_S:.0f} s: "
            f"{'met' if picks and worst_pick <= PICK_FLOOR_S else 'NOT met'})"
        )
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m app.bench.app", description=__doc__)
    parser.add_argument("--scenes", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    print(format_trials(bench_app(args.scenes, args.seed)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
