"""The app's settings, checked before the app's modules load (torch, viser, the simulator:
seconds), so that bad input to `refground app` is answered at once."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from app.errors import AppError
from app.web.config import ViewConfig
from grounding import DEFAULT_WEIGHTS

ASR_CHOICES = ("auto", "pocketsphinx", "vosk", "none")


@dataclass(frozen=True)
class AppConfig:
    """The app's settings; the defaults are the offline demo: scene 0, 8 objects, 127.0.0.1:8080.

    asr picks the speech engine ("none": typing only); mic the input device for "Speak" (None:
    the default input; an index or words of its name); log appends the dialogue as JSON lines;
    speak says the robot's lines with espeak-ng when it is installed; cloud_hz is how often the
    point cloud is re-rendered (per simulated second, at half the camera's resolution) while the
    arm picks or places something.
    """

    seed: int = 0
    objects: int = 8
    host: str = "127.0.0.1"
    port: int = 8080
    asr: str = "auto"
    mic: str | None = None
    log: Path | None = None
    speak: bool = True
    weights: Path = DEFAULT_WEIGHTS
    max_points: int = 80_000
    point_size: float = 0.005
    stream_hz: float = 25.0
    cloud_hz: float = 1.0
    view: ViewConfig = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        view = ViewConfig(
            seed=self.seed,
            objects=self.objects,
            host=self.host,
            port=self.port,
            max_points=self.max_points,
            point_size=self.point_size,
            stream_hz=self.stream_hz,
        )
        object.__setattr__(self, "view", view)
        if self.asr not in ASR_CHOICES:
            raise AppError(f"asr must be one of {', '.join(ASR_CHOICES)}, got {self.asr!r}.")
        if not 0.2 <= self.cloud_hz <= 10:
            raise AppError(f"cloud_hz must be from 0.2 to 10, got {self.cloud_hz}.")
        if self.log is not None and not Path(self.log).parent.is_dir():
            raise AppError(f"cannot write the log {self.log}: its folder does not exist.")
        if not Path(self.weights).is_file():
            raise AppError(f"weights file {self.weights} does not exist.")
