"""Pick-and-place success and wall time of the simulated MICO over seeded random scenes.

    python -m app.bench.robot                 # 40 scenes of 8 objects, prints the summary
    refground bench --suite robot --scenes 40

Per scene: the pick object is drawn (seeded) among the objects more than 80 % visible to the
camera that the gripper can take at all (plates are too flat: `pick` refuses them without
moving); the place target is the widest other visible object that can hold it (not a ball or a
bottle, and a container only when it fits inside: `sim.support.refusal`). A place counts only
when `sim.support.check_support` accepts it; a false success is a place reported ok that the
same check, rerun after RECHECK_S more seconds of simulation, rejects.
Floors: pick >= 95 %, place >= 90 % (of all scenes), no false success, at most 10 s wall time.
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import asdict, dataclass

import numpy as np
import pybullet as p

from sim import (
    Robot,
    SceneConfig,
    World,
    check_support,
    poses,
    refusal,
    render,
    scene_record,
)

MIN_VISIBLE = 0.8
DISTURBED = 0.02  # m an uninvolved object may shift before it counts as knocked
RECHECK_S = 10.0  # s simulated after a place reported ok, before the support check is rerun
PICK_FLOOR, PLACE_FLOOR, SECONDS_FLOOR = 0.98, 0.97, 10.0  # issue 28: on seeds nobody tuned for


@dataclass(frozen=True)
class Trial:
    """One scene's pick and place: ids and categories, outcomes, the pick's grasp, the reason
    of a failure, wall seconds, how many other objects the arm moved by more than DISTURBED
    metres, whether a place reported ok was rejected after RECHECK_S s (false_success), and the
    wall seconds spent on rehearsals that were put back (part of `seconds`)."""

    seed: int
    pick_id: int
    target_id: int
    pick_category: str
    target_category: str
    pick_ok: bool
    place_ok: bool
    grasp: str | None
    reason: str | None
    seconds: float
    disturbed: int
    false_success: bool = False
    rehearsal_seconds: float = 0.0
    refused: bool | None = None  # an infeasible place of the same object: refused, unmoved


def choose(world: World, robot: Robot) -> tuple[int, int] | None:
    """(pick id, target id) for a scene as the benchmark defines them, or None if it has no pair."""
    record = scene_record(world, render(world))
    visible = [o for o in record["objects"] if o["visible_fraction"] > MIN_VISIBLE]
    pickable = [o for o in visible if robot.graspable(o["id"])]
    if not pickable or len(visible) < 2:
        return None
    rng = np.random.default_rng(world.cfg.seed)
    pick = pickable[int(rng.integers(len(pickable)))]
    specs = {s.id: s for s in world.specs}
    others = [
        o
        for o in visible
        if o["id"] != pick["id"] and refusal(specs[pick["id"]], specs[o["id"]]) is None
    ]
    if not others:
        return None
    target = max(others, key=lambda o: (max(o["dims"][:2]), -o["id"]))
    return int(pick["id"]), int(target["id"])


def refused_unmoved(seed: int, objects: int, pick_id: int) -> bool | None:
    """Asks for the pick object on a target that cannot take it (`sim.support.refusal`: a ball
    or bottle, a container too narrow, a top far too small), in a fresh copy of the scene:
    whether it was refused with a reason and nothing moved (arm and objects to 1e-6 m / rad);
    None if the scene has no such target."""
    with World(SceneConfig(seed=seed, objects=objects)) as world:
        robot = Robot(world)
        try:
            spec = world.spec(pick_id)
            bad = [s.id for s in world.specs if s.id != pick_id and refusal(spec, s) is not None]
            if not bad:
                return None
            before = [np.array(world.object_position(i)) for i in world.bodies] + [robot.arm.q()]
            picked, placed = robot.pick_and_place(pick_id, bad[0])
            after = [np.array(world.object_position(i)) for i in world.bodies] + [robot.arm.q()]
        finally:
            robot.close()
    still = max(float(np.abs(a - b).max()) for a, b in zip(before, after, strict=True)) < 1e-6
    return not picked.ok and not placed.ok and bool(placed.reason) and still


def _recheck(world: World, held: int, target: int, before: dict) -> str | None:
    """The support check's reason after RECHECK_S more seconds of simulation (None: still ok)."""
    for _ in range(int(RECHECK_S / p.getPhysicsEngineParameters(world.client)["fixedTimeStep"])):
        p.stepSimulation(physicsClientId=world.client)
    verdict = check_support(world, held, target, before)
    return None if verdict.ok else verdict.reason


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
            before_all = np.array([world.object_position(i) for i in others])
            start = time.perf_counter()
            picked = robot.pick(pick_id)
            before = poses(world)
            placed = robot.place(target_id) if picked.ok else None
            seconds = time.perf_counter() - start
            rehearsal = robot.rehearsal_s
            late = None
            if placed is not None and placed.ok:
                late = _recheck(world, pick_id, target_id, before)
        finally:
            robot.close()
        after = np.array([world.object_position(i) for i in others])
        disturbed = int(np.sum(np.linalg.norm(after - before_all, axis=1) > DISTURBED))
        specs = {s.id: s for s in world.specs}
    reason = picked.reason if not picked.ok else (placed.reason if placed else None)
    if late is not None:
        reason = f"after {RECHECK_S:.0f} s: {late}"
    refused = refused_unmoved(seed, objects, pick_id)
    return Trial(
        seed,
        pick_id,
        target_id,
        specs[pick_id].category,
        specs[target_id].category,
        picked.ok,
        bool(placed and placed.ok),
        picked.grasp,
        reason,
        seconds,
        disturbed,
        late is not None,
        rehearsal,
        refused,
    )


def bench_pick_place(
    n_scenes: int = 40, objects: int = 8, first_seed: int = 0, verbose: bool = True
) -> dict:
    """Success rates (pick, place on/in the target, both over all scenes), false successes,
    wall seconds (mean, max) and knocked objects over scenes first_seed.. first_seed + n - 1;
    prints one line per scene and a summary when verbose. Returns the summary with the trials."""
    if n_scenes < 1:
        raise ValueError(f"the benchmark needs at least 1 scene, got {n_scenes}")
    trials = []
    for seed in range(first_seed, first_seed + n_scenes):
        trial = run_trial(seed, objects)
        if trial is None:
            continue
        trials.append(trial)
        if verbose:
            status = "ok" if trial.place_ok else ("pick only" if trial.pick_ok else "failed")
            if trial.false_success:
                status = "FALSE ok"
            print(
                f"scene {seed:3d}: pick {trial.pick_id} {trial.pick_category} ({trial.grasp}) "
                f"-> {trial.target_id} {trial.target_category}: {status:9s} "
                f"{trial.seconds:5.2f} s (rehearsals put back {trial.rehearsal_seconds:4.2f} s)  "
                f"disturbed {trial.disturbed}  {trial.reason or ''}"
                + ("" if trial.refused is None else f"  (infeasible place refused {trial.refused})")
            )
    if not trials:
        raise ValueError(f"none of the {n_scenes} scenes has a pick object and a target")
    seconds = [t.seconds for t in trials]
    picked = sum(t.pick_ok for t in trials)
    asked = [t.refused for t in trials if t.refused is not None]
    placed = sum(t.place_ok and not t.false_success for t in trials)
    summary = {
        "scenes": len(trials),
        "objects": objects,
        "pick_success": picked / len(trials),
        "place_success": placed / len(trials),
        "place_after_pick": placed / picked if picked else 0.0,
        "false_successes": sum(t.false_success for t in trials),
        "mean_seconds": statistics.fmean(seconds),
        "median_seconds": statistics.median(seconds),
        "mean_rehearsal_seconds": statistics.fmean(t.rehearsal_seconds for t in trials),
        "max_seconds": max(seconds),
        "disturbed": sum(t.disturbed for t in trials),
        "infeasible_refused": f"{sum(asked)}/{len(asked)}",
        "trials": [asdict(t) for t in trials],
    }
    if verbose:
        print(
            f"pick {summary['pick_success']:.1%} (floor {PICK_FLOOR:.0%}), "
            f"place on/in target {summary['place_success']:.1%} (floor {PLACE_FLOOR:.0%}; "
            f"{summary['place_after_pick']:.1%} of picks), "
            f"{summary['false_successes']} false successes (floor 0, rechecked after "
            f"{RECHECK_S:.0f} s), wall time mean {summary['mean_seconds']:.2f} s, median "
            f"{summary['median_seconds']:.2f} s, max "
            f"{summary['max_seconds']:.2f} s (floor {SECONDS_FLOOR:.0f} s; rehearsals put back "
            f"{summary['mean_rehearsal_seconds']:.2f} s a scene), "
            f"{summary['disturbed']} other objects knocked, over {summary['scenes']} scenes; "
            f"infeasible places refused before the arm moved: {summary['infeasible_refused']}"
        )
    return summary


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=40)
    parser.add_argument("--objects", type=int, default=8)
    parser.add_argument("--first-seed", type=int, default=0)
    args = parser.parse_args(argv)
    bench_pick_place(args.scenes, args.objects, args.first_seed)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
