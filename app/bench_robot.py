"""Pick-and-place success and wall time of the simulated MICO over seeded random scenes.

    python -m app.bench_robot                 # 20 scenes of 8 objects, prints the summary

Per scene: the pick object is drawn (seeded) among the objects more than 80 % visible to the
camera that the gripper can take at all (plates are too flat: `pick` refuses them without
moving); the place target is the widest other visible object. Floors: pick >= 90 %,
place-on-target >= 80 %, a pick-and-place in at most 10 s wall time.
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import asdict, dataclass

import numpy as np

from sim import Robot, SceneConfig, World, render, scene_record

MIN_VISIBLE = 0.8
DISTURBED = 0.02  # m an uninvolved object may shift before it counts as knocked
PICK_FLOOR, PLACE_FLOOR, SECONDS_FLOOR = 0.9, 0.8, 10.0


@dataclass(frozen=True)
class Trial:
    """One scene's pick and place: ids, outcomes, the pick's grasp and reason, wall seconds, and
    how many other objects the arm moved by more than DISTURBED metres."""

    seed: int
    pick_id: int
    target_id: int
    pick_ok: bool
    place_ok: bool
    grasp: str | None
    reason: str | None
    seconds: float
    disturbed: int


def choose(world: World, robot: Robot) -> tuple[int, int] | None:
    """(pick id, target id) for a scene as the benchmark defines them, or None if it has no pair."""
    record = scene_record(world, render(world))
    visible = [o for o in record["objects"] if o["visible_fraction"] > MIN_VISIBLE]
    pickable = [o for o in visible if robot.graspable(o["id"])]
    if not pickable or len(visible) < 2:
        return None
    rng = np.random.default_rng(world.cfg.seed)
    pick = pickable[int(rng.integers(len(pickable)))]
    others = [o for o in visible if o["id"] != pick["id"]]
    target = max(others, key=lambda o: (max(o["dims"][:2]), -o["id"]))
    return int(pick["id"]), int(target["id"])


def run_trial(seed: int, objects: int) -> Trial | None:
    """Builds scene `seed`, picks and places as `choose` says; None if the scene has no pair."""
    with World(SceneConfig(seed=seed, objects=objects)) as world:
        robot = Robot(world)
        try:
            pair = choose(world, robot)
            if pair is None:
                return None
            pick_id, target_id = pair
            others = [i for i in world.bodies if i not in pair]
            before = np.array([world.object_position(i) for i in others])
            start = time.perf_counter()
            picked = robot.pick(pick_id)
            placed = robot.place(target_id) if picked.ok else None
            seconds = time.perf_counter() - start
        finally:
            robot.close()
        after = np.array([world.object_position(i) for i in others])
        disturbed = int(np.sum(np.linalg.norm(after - before, axis=1) > DISTURBED))
    reason = picked.reason if not picked.ok else (placed.reason if placed else None)
    return Trial(
        seed,
        pick_id,
        target_id,
        picked.ok,
        bool(placed and placed.ok),
        picked.grasp,
        reason,
        seconds,
        disturbed,
    )


def bench_pick_place(
    n_scenes: int = 20, objects: int = 8, first_seed: int = 0, verbose: bool = True
) -> dict:
    """Success rates (pick, place on target), wall seconds (mean, max) and knocked objects over
    scenes first_seed.. first_seed + n - 1; prints one line per scene and a summary when verbose.
    Returns the summary with the trials."""
    trials = []
    for seed in range(first_seed, first_seed + n_scenes):
        trial = run_trial(seed, objects)
        if trial is None:
            continue
        trials.append(trial)
        if verbose:
            status = "ok" if trial.place_ok else ("pick only" if trial.pick_ok else "failed")
            print(
                f"scene {seed:3d}: pick {trial.pick_id} ({trial.grasp}) -> {trial.target_id}: "
                f"{status:9s} {trial.seconds:5.2f} s  disturbed {trial.disturbed}  "
                f"{trial.reason or ''}"
            )
    if not trials:
        raise ValueError(f"none of the {n_scenes} scenes has a pick object and a target")
    seconds = [t.seconds for t in trials]
    summary = {
        "scenes": len(trials),
        "objects": objects,
        "pick_success": sum(t.pick_ok for t in trials) / len(trials),
        "place_success": sum(t.place_ok for t in trials) / len(trials),
        "mean_seconds": statistics.fmean(seconds),
        "max_seconds": max(seconds),
        "disturbed": sum(t.disturbed for t in trials),
        "trials": [asdict(t) for t in trials],
    }
    if verbose:
        print(
            f"pick {summary['pick_success']:.0%} (floor {PICK_FLOOR:.0%}), "
            f"place on target {summary['place_success']:.0%} (floor {PLACE_FLOOR:.0%}), "
            f"wall time mean {summary['mean_seconds']:.2f} s, max {summary['max_seconds']:.2f} s "
            f"(floor {SECONDS_FLOOR:.0f} s), {summary['disturbed']} other objects knocked, "
            f"over {summary['scenes']} scenes"
        )
    return summary


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=20)
    parser.add_argument("--objects", type=int, default=8)
    parser.add_argument("--first-seed", type=int, default=0)
    args = parser.parse_args(argv)
    bench_pick_place(args.scenes, args.objects, args.first_seed)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
