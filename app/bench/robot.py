"""Pick-and-place success and wall time of the simulated MICO over seeded random scenes.

    python -m app.bench.robot                 # 40 scenes of 8 objects, prints the summary
    refground bench --suite robot --scenes 40
    refground bench --suite robot --sensor d435   # the pick found from the sensor frame's proposals

Per scene: the pick object is drawn (seeded) among the objects more than 80 % visible to the
camera that the gripper can take at all (plates are too flat: `pick` refuses them without
moving); the place target is the widest other visible object that can hold it (not a ball or a
bottle, and a container only when it fits inside: `sim.support.refusal`). A place counts only
when `sim.support.check_support` accepts it; a false success is a place reported ok that the
same check, rerun after RECHECK_S more seconds of simulation, rejects.
Floors: pick >= 95 %, place >= 90 % (of all scenes), no false success, at most 10 s wall time.
With a sensor model (sim/sensor.py) the pick is found as the dialogue finds it: the camera frame
as that sensor gives it (noise seeded by the scene's seed), its segmented proposals, the one
that is the pick object (box IoU > 0.5 with the object's visible pixels), and
`Robot.pick_at(its centroid, half its narrow side)`; the pick counts only when the arm took
that object (floor 95 %, issue 32). The place target stays the ground-truth id.
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import asdict, dataclass

import numpy as np
import pybullet as p

from app.bridge.frames import to_frame
from grounding import box_iou, propose
from sim import (
    Robot,
    SceneConfig,
    World,
    apply_sensor,
    check_support,
    poses,
    refusal,
    render,
    scene_record,
)
from sim.sensor import SENSOR_NAMES, check_sensor
from sim.skills import SkillResult

MIN_VISIBLE = 0.8
DISTURBED = 0.02  # m an uninvolved object may shift before it counts as knocked
RECHECK_S = 10.0  # s simulated after a place reported ok, before the support check is rerun
PICK_FLOOR, PLACE_FLOOR, SECONDS_FLOOR = 0.98, 0.97, 10.0  # issue 28: on seeds nobody tuned for
SENSOR_PICK_FLOOR = 0.95  # issue 32: the pick found from a sensor model's proposals
MIN_IOU = 0.5  # a proposal is the object when their boxes overlap this much (RefCOCO's criterion)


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
    # With a sensor model: metres from the proposal's centroid to the object's, on the table.
    centroid_error: float | None = None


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


def pick_from_proposals(
    world: World, robot: Robot, pick_id: int, sensor: str
) -> tuple[SkillResult, float | None]:
    """Picks `pick_id` as the dialogue would on the frame `sensor` gives: `pick_at` the centroid
    of the proposal that is the object; a miss when no proposal is it or the arm took another.
    Also the distance (m, on the table) from that centroid to the object's position."""
    rendered = render(world)
    ys, xs = np.nonzero(rendered.seg == pick_id)
    if not len(xs):
        return SkillResult(False, None, "it is not in view", pick_id), None
    truth = np.array([[xs.min(), ys.min(), xs.max() + 1, ys.max() + 1]], float)
    proposals = propose(to_frame(apply_sensor(rendered, sensor, world.cfg.seed)))
    boxes = np.array([p.box for p in proposals], float).reshape(-1, 4)
    iou = box_iou(boxes, truth)[:, 0]
    if not len(proposals) or iou.max() <= MIN_IOU:
        return SkillResult(False, None, f"no {sensor} proposal is it", pick_id), None
    found = proposals[int(np.argmax(iou))]
    if found.centroid is None or found.extent is None:
        return SkillResult(False, None, "its proposal has no 3D position", pick_id), None
    where = world.object_position(pick_id)[:2]
    error = float(np.linalg.norm(np.subtract(found.centroid[:2], where)))
    picked = robot.pick_at(found.centroid, 0.5 * min(found.extent[:2]))
    if picked.ok and picked.object_id != pick_id:
        return SkillResult(False, picked.grasp, f"took object {picked.object_id}", pick_id), error
    return picked, error


def run_trial(seed: int, objects: int, sensor: str = "clean") -> Trial | None:
    """Builds scene `seed`, picks and places as `choose` says (the pick from `sensor`'s proposals
    unless "clean"); None if the scene has no pair."""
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
            error = None
            if sensor == "clean":
                picked = robot.pick(pick_id)
            else:
                picked, error = pick_from_proposals(world, robot, pick_id, sensor)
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
        error,
    )


def bench_pick_place(
    n_scenes: int = 40,
    objects: int = 8,
    first_seed: int = 0,
    verbose: bool = True,
    sensor: str = "clean",
) -> dict:
    """Success rates (pick, place on/in the target, both over all scenes), false successes,
    wall seconds (mean, max) and knocked objects over scenes first_seed.. first_seed + n - 1;
    prints one line per scene and a summary when verbose. Returns the summary with the trials.
    A `sensor` other than "clean" finds the pick from that sensor model's proposals."""
    if n_scenes < 1:
        raise ValueError(f"the benchmark needs at least 1 scene, got {n_scenes}")
    check_sensor(sensor)
    trials = []
    for seed in range(first_seed, first_seed + n_scenes):
        trial = run_trial(seed, objects, sensor)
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
                + (
                    ""
                    if trial.centroid_error is None
                    else f"  proposal centroid {1000 * trial.centroid_error:.0f} mm off"
                )
            )
    if not trials:
        raise ValueError(f"none of the {n_scenes} scenes has a pick object and a target")
    seconds = [t.seconds for t in trials]
    picked = sum(t.pick_ok for t in trials)
    asked = [t.refused for t in trials if t.refused is not None]
    placed = sum(t.place_ok and not t.false_success for t in trials)
    errors = [t.centroid_error for t in trials if t.centroid_error is not None]
    summary = {
        "scenes": len(trials),
        "objects": objects,
        "sensor": sensor,
        "pick_floor": PICK_FLOOR if sensor == "clean" else SENSOR_PICK_FLOOR,
        "median_centroid_error_m": statistics.median(errors) if errors else None,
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
            f"pick {summary['pick_success']:.1%} (floor {summary['pick_floor']:.0%}"
            + ("" if sensor == "clean" else f", from {sensor} proposals")
            + "), "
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
    parser.add_argument("--sensor", choices=SENSOR_NAMES, default="clean")
    args = parser.parse_args(argv)
    bench_pick_place(args.scenes, args.objects, args.first_seed, sensor=args.sensor)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
