"""Scene folders on disk (CONTRACT.md `refground scene`): rgb.png, depth.png, camera.json,
ignore.png, scene.json, written all at once or not at all.

    save_scene("out/scene3", SceneConfig(seed=3, objects=8))
"""

from __future__ import annotations

import json
import os
import re
import shutil
import tempfile
from pathlib import Path

import numpy as np
from PIL import Image

from sim.camera import CameraConfig, RenderedFrame, render, scene_record
from sim.errors import SimError
from sim.scene import SceneConfig
from sim.sensor import apply_sensor, check_sensor
from sim.world import World

DEPTH_SCALE = 0.001  # metres per unit of depth.png (millimetres)
FILES = ("rgb.png", "depth.png", "camera.json", "ignore.png", "scene.json")


def _round(value: float, digits: int) -> float:
    return round(float(value), digits) + 0.0  # + 0.0 turns -0.0 into 0.0


def camera_record(frame: RenderedFrame) -> dict:
    """The camera.json dict: image size, intrinsics (pixels), depth scale, T_world_from_camera."""
    h, w = frame.depth.shape
    K = frame.K
    return {
        "width": w,
        "height": h,
        "fx": _round(K[0, 0], 6),
        "fy": _round(K[1, 1], 6),
        "cx": _round(K[0, 2], 6),
        "cy": _round(K[1, 2], 6),
        "depth_scale": DEPTH_SCALE,
        "T_world_from_camera": [[_round(v, 8) for v in row] for row in frame.T_world_from_camera],
    }


def _json(obj: dict) -> str:
    """Indented JSON with each list of numbers on one line."""
    text = json.dumps(obj, indent=2)
    return re.sub(r"\[([^\[\]{}\"]*)\]", lambda m: "[" + " ".join(m[1].split()) + "]", text) + "\n"


def _write_files(folder: Path, frame: RenderedFrame, record: dict) -> None:
    Image.fromarray(frame.rgb, "RGB").save(folder / "rgb.png")
    depth_mm = np.clip(np.round(frame.depth / DEPTH_SCALE), 0, 65535).astype(np.uint16)
    Image.fromarray(depth_mm).save(folder / "depth.png")
    Image.fromarray(frame.ignore.astype(np.uint8) * 255, "L").save(folder / "ignore.png")
    (folder / "camera.json").write_text(_json(camera_record(frame)))
    (folder / "scene.json").write_text(_json(record))


def _replace_all(tmp: Path, out: Path) -> None:
    """Moves the FILES from tmp into the existing folder out, all or none: the old ones are
    first moved aside into tmp/.old, and moved back if any rename fails."""
    old = tmp / ".old"
    old.mkdir()
    moved_aside: list[str] = []
    moved_in: list[str] = []
    try:
        for name in FILES:
            if (out / name).exists() or (out / name).is_symlink():
                os.replace(out / name, old / name)
                moved_aside.append(name)
        for name in FILES:
            os.replace(tmp / name, out / name)
            moved_in.append(name)
    except OSError:
        for name in moved_in:
            os.replace(out / name, tmp / name)
        for name in moved_aside:
            os.replace(old / name, out / name)
        raise


def write_scene(out_dir: str | Path, frame: RenderedFrame, record: dict) -> Path:
    """Writes the scene folder: the files go to a temporary folder beside out_dir, which is then
    renamed into place (or, where out_dir exists, the files are moved in all or none, so the
    folder never mixes an old scene with a new one)."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise SimError(f"cannot write the scene to {out}: it exists and is not a folder.")
    for name in FILES:
        if (out / name).is_dir():
            raise SimError(f"cannot write the scene to {out}: {out / name} is a folder.")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
        umask = os.umask(0)
        os.umask(umask)
        tmp.chmod(0o777 & ~umask)  # mkdtemp makes it private; the scene folder is an ordinary one
    except OSError as exc:
        raise SimError(f"cannot write the scene to {out}: {exc.strerror or exc}.") from None
    try:
        _write_files(tmp, frame, record)
        if out.is_dir():
            if not os.access(out, os.W_OK | os.X_OK):
                raise PermissionError(13, "Permission denied")
            _replace_all(tmp, out)
        else:
            os.rename(tmp, out)
    except OSError as exc:
        raise SimError(f"cannot write the scene to {out}: {exc.strerror or exc}.") from None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return out


def save_scene(
    out_dir: str | Path,
    cfg: SceneConfig,
    cam: CameraConfig | None = None,
    robot: bool = True,
    sensor: str = "clean",
) -> dict:
    """Builds scene cfg, renders it, gives colour and depth as `sensor` would (sim/sensor.py;
    noise seeded by the scene's seed) and writes its folder; returns the scene.json dict (the
    ground truth, the same whatever the sensor)."""
    check_sensor(sensor)
    with World(cfg, robot=robot) as world:
        frame = render(world, cam or CameraConfig())
        record = scene_record(world, frame)
    write_scene(out_dir, apply_sensor(frame, sensor, cfg.seed), record)
    return record
