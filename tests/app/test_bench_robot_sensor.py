"""`bench --suite robot --sensor`: the pick found as the dialogue finds it, from a sensor model's
proposals (`pick_at` the proposal's centroid and extent), on a real scene with the real arm; and
the centroids it picks at, from the points the noisy frame has, beside the clean frame's."""

from __future__ import annotations

import numpy as np
import pytest

from app.bench.robot import bench_pick_place, pick_from_proposals
from app.bridge.frames import to_frame
from app.cli import main
from grounding import box_iou, propose
from sim import Robot, SceneConfig, World, apply_sensor, render


def test_the_pick_comes_from_the_d435_proposal_of_the_object() -> None:
    summary = bench_pick_place(n_scenes=1, first_seed=0, verbose=False, sensor="d435")
    (trial,) = summary["trials"]
    assert summary["sensor"] == "d435" and summary["pick_floor"] == 0.95
    assert trial["pick_ok"], trial["reason"]
    # The proposal's centroid is the mean of the points the noisy frame has of the object.
    assert trial["centroid_error"] is not None and trial["centroid_error"] < 0.04


def test_an_object_not_in_the_frame_is_a_miss_without_moving() -> None:
    with World(SceneConfig(seed=0, objects=8)) as world:
        robot = Robot(world)
        try:
            q = robot.arm.q()
            absent = max(world.bodies) + 1  # an id no object of the scene has
            picked, error = pick_from_proposals(world, robot, absent, "d435")
            assert not picked.ok and error is None and "not in view" in (picked.reason or "")
            assert (robot.arm.q() == q).all()
        finally:
            robot.close()


def test_sensor_is_refused_for_suites_that_do_not_measure_it(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["bench", "--suite", "scene", "--sensor", "d435"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "--suite robot" in err


def test_centroids_from_the_points_a_sensor_frame_has_stay_where_the_clean_ones_are() -> None:
    shifts = []
    for seed in range(3):
        with World(SceneConfig(seed=seed, objects=8)) as world:
            rendered = render(world)
        clean = propose(to_frame(rendered))
        for sensor in ("d435", "kinect"):
            noisy = propose(to_frame(apply_sensor(rendered, sensor, seed)))
            assert all(p.centroid is not None and p.mask.any() for p in noisy)
            iou = box_iou(np.array([p.box for p in clean]), np.array([p.box for p in noisy]))
            for i, p in enumerate(clean):
                j = int(np.argmax(iou[i]))
                if iou[i, j] > 0.5:
                    q = noisy[j].centroid
                    assert p.centroid is not None and q is not None
                    shifts.append(float(np.linalg.norm(np.subtract(p.centroid, q)[:2])))
    # 48 objects: border dropout, holes and noise move the mean of an object's points by about
    # 2 mm (a split rim or a lost face by up to 2.5 cm); the pick_at tolerance is 6 cm.
    assert len(shifts) >= 45
    assert np.median(shifts) < 0.004 and np.mean(np.array(shifts) < 0.010) >= 0.85, shifts
