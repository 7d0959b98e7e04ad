"""`refground view`: the cloud's geometry, the panel driving the real simulation from a browser,
and the command line's answers to bad input."""

from __future__ import annotations

import socket
from collections.abc import Callable

import numpy as np
import pytest
from playwright.sync_api import Page

from app.cli import build_parser, main
from app.web.cloud import world_cloud
from app.web.config import ViewConfig, ViewError, check_port_free
from app.web.view import SceneView, object_label
from sim import render

# Scene 0's object 2 is a large gray bottle that the arm takes with a forward grasp.
BOTTLE = 2


def _object_points(view: SceneView, object_id: int) -> np.ndarray:
    """World points (N, 3) of the pixels the camera sees of one object in the view's frame."""
    frame = view.frame
    points, _ = world_cloud(frame, max_points=frame.depth.size)
    keep = (frame.depth > 0) & ~frame.ignore
    return points[frame.seg[keep] == object_id]


@pytest.mark.slow
def test_cloud_points_of_an_object_lie_on_it_in_world_coordinates(scene_view: SceneView) -> None:
    table = _object_points(scene_view, 0)
    assert np.abs(np.median(table[:, 2])) < 0.003
    for spec in scene_view.world.specs:
        seen = _object_points(scene_view, spec.id)
        if len(seen) < 50:
            continue
        centre = np.array(scene_view.world.object_position(spec.id))
        assert np.linalg.norm(np.median(seen[:, :2], axis=0) - centre[:2]) < 0.6 * max(spec.dims)
        assert seen[:, 2].max() <= spec.dims[2] + 0.01


@pytest.mark.slow
def test_pick_button_in_the_browser_lifts_the_object(
    scene_view: SceneView, open_page: Callable[[str], Page]
) -> None:
    world = scene_view.world
    z_before = world.object_position(BOTTLE)[2]
    q_before = scene_view.robot.arm.q()
    seen_before = _object_points(scene_view, BOTTLE)
    page = open_page(scene_view.url)
    assert "viser" in page.title().lower()
    pick = page.get_by_role("button", name="Pick")
    pick.wait_for(timeout=60_000)
    page.get_by_role("combobox").first.click()
    label = object_label(next(s for s in world.specs if s.id == BOTTLE))
    page.get_by_role("option", name=label).click()
    pick.click()
    page.get_by_text(f"Pick {BOTTLE}:").wait_for(timeout=60_000)
    scene_view.wait_idle(timeout=10)
    assert f"Pick {BOTTLE}: done" in scene_view.status, scene_view.status
    assert scene_view.robot.holding == BOTTLE
    assert world.object_position(BOTTLE)[2] > z_before + 0.05
    assert np.abs(scene_view.robot.arm.q() - q_before).max() > 0.1
    seen_after = _object_points(scene_view, BOTTLE)
    assert np.median(seen_after[:, 2]) > np.median(seen_before[:, 2]) + 0.05


@pytest.mark.slow
def test_new_scene_replaces_the_world_and_the_object_list(scene_view: SceneView) -> None:
    first = [object_label(s) for s in scene_view.world.specs]
    scene_view.new_scene(5, objects=4)
    labels = [object_label(s) for s in scene_view.world.specs]
    assert scene_view.world.cfg.seed == 5 and len(labels) == 4 and labels != first
    assert scene_view.choices == tuple(labels)
    assert scene_view.frame.seg.max() > 0
    assert render(scene_view.world).rgb.shape == scene_view.frame.rgb.shape


def test_view_binds_loopback_port_8080_by_default() -> None:
    args = build_parser().parse_args(["view"])
    assert (args.host, args.port, args.seed, args.objects) == ("127.0.0.1", 8080, 0, 8)


@pytest.mark.parametrize("argv", [["--seed", "-1"], ["--objects", "31"], ["--port", "70000"]])
def test_bad_view_input_is_one_line_and_exit_2(
    argv: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["view", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("refground: error: ") and err.count("\n") == 1


def test_port_in_use_is_one_line_and_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        with pytest.raises(ViewError, match=str(port)):
            check_port_free("127.0.0.1", port)
        assert main(["view", "--port", str(port)]) == 2
    err = capsys.readouterr().err
    assert "--port" in err and err.count("\n") == 1


def test_config_names_the_bad_value() -> None:
    with pytest.raises(ViewError, match="max_points"):
        ViewConfig(max_points=10)
