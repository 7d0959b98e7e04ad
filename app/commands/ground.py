"""`refground ground`: ground a referring expression in a scene folder, a seed, or a batch.

    refground ground --seed 3 --query "the red cup left of the bowl" --json
    refground ground --scene out/scene3 --query "the leftmost bowl" --proposals gt
    refground ground --batch requests.jsonl      # one JSON result line per request line

Bad input (an empty or over-long query, unreadable images) is one error line and exit 2; in a
batch it is that line's {"error": ...} answer. What can be checked (the query, the scene, the
weights file) is checked before torch loads or a model is built, so such an answer takes well
under a second.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

from app.bridge import TORCH_THREADS
from grounding import (
    COMBINES,
    DEFAULT_WEIGHTS,
    GroundingError,
    check_combine,
    check_query,
    check_weights,
    clean_text,
)

if TYPE_CHECKING:
    from grounding import Frame, Grounder, GroundingResult

PROPOSALS = ("segment", "gt")


@dataclass(frozen=True)
class Request:
    """One grounding request: a scene folder or a simulator seed (with its object count), the
    query, proposals ("segment" from RGB-D, "gt" from scene.json boxes), how pair scores
    combine, and boxes (XYXY pixels) the user already rejected."""

    query: str
    scene: Path | None = None
    seed: int | None = None
    objects: int = 8
    proposals: str = "segment"
    combine: str = "noisy-or"
    exclude: tuple[tuple[float, float, float, float], ...] = ()

    def __post_init__(self) -> None:
        if (self.scene is None) == (self.seed is None):
            raise GroundingError("a request needs exactly one of a scene folder or a seed.")
        if self.proposals not in PROPOSALS:
            raise GroundingError(
                f"proposals must be one of {', '.join(PROPOSALS)}, got {self.proposals!r}."
            )
        check_combine(self.combine)
        object.__setattr__(self, "query", check_query(self.query))

    @property
    def scene_key(self) -> tuple[Any, ...]:
        """Requests with equal keys share one `Grounder.load`."""
        where = ("scene", str(self.scene.resolve())) if self.scene else ("seed", self.seed)
        return (*where, self.objects if self.seed is not None else None, self.proposals)


@dataclass(frozen=True)
class GroundConfig:
    """What `refground ground` does: the requests (or a --batch file of them, "-" = stdin),
    the proposals / combine defaults for batch lines, the weights, the output form."""

    requests: tuple[Request, ...] = ()
    batch: Path | None = None
    proposals: str = "segment"
    combine: str = "noisy-or"
    weights: Path = DEFAULT_WEIGHTS
    as_json: bool = False
    plot: Path | None = None

    def __post_init__(self) -> None:
        if (self.batch is None) == (not self.requests):
            raise GroundingError("give either requests or a --batch file, not both or neither.")
        if self.batch is not None and self.plot is not None:
            raise GroundingError("--plot draws one query; it does not work with --batch.")
        if self.plot is not None:
            check_plot_path(self.plot)
        check_weights(self.weights)


def _gt_boxes(scene: dict[str, Any], source: str, size: tuple[int, int]) -> list[list[float]]:
    """Only the `box` of each object of a scene.json dict (never category, colour or id); each
    must be four finite numbers x1 < x2, y1 < y2 inside the (width, height) image."""
    try:
        boxes = [[float(v) for v in obj["box"]] for obj in scene["objects"]]
    except (KeyError, TypeError, ValueError) as exc:
        raise GroundingError(f"{source} has no valid object boxes ({exc}).") from exc
    w, h = size
    for number, box in enumerate(boxes, start=1):
        if len(box) != 4 or not all(math.isfinite(v) for v in box):
            raise GroundingError(f"{source}: object {number}'s box {box} is not 4 finite numbers.")
        x1, y1, x2, y2 = box
        if not (x2 > x1 and y2 > y1):
            raise GroundingError(f"{source}: object {number}'s box {box} needs x2 > x1, y2 > y1.")
        if x1 < 0 or y1 < 0 or x2 > w or y2 > h:
            raise GroundingError(
                f"{source}: object {number}'s box {box} lies outside the {w}x{h} image."
            )
    return boxes


def _scene_input(request: Request) -> tuple[Frame, list[list[float]] | None]:
    """The frame of a request and, for gt proposals, its ground-truth boxes."""
    from grounding import load_frame

    if request.seed is not None:
        from app.bridge.frames import render_seed

        frame, record = render_seed(request.seed, request.objects)
        if request.proposals != "gt":
            return frame, None
        return frame, _gt_boxes(record, f"scene {request.seed}", frame.size)
    assert request.scene is not None
    frame = load_frame(request.scene)
    if request.proposals != "gt":
        return frame, None
    path = request.scene / "scene.json"
    if not path.is_file():
        raise GroundingError(f"--proposals gt needs {path} (with object boxes); it is missing.")
    try:
        record = json.loads(path.read_bytes())
    except (OSError, ValueError) as exc:
        raise GroundingError(f"{path} is not valid JSON ({exc}).") from exc
    if not isinstance(record, dict):
        raise GroundingError(f"{path} must hold a JSON object with an objects list.")
    return frame, _gt_boxes(record, str(path), frame.size)


class Session:
    """One Grounder that keeps the last scene loaded, so consecutive requests on the same
    scene cost one `load` (proposals, features, captions) and a cheap `query` each."""

    def __init__(self, grounder: Grounder) -> None:
        self.grounder = grounder
        self._key: tuple[Any, ...] | None = None

    def answer(
        self, request: Request, scene: tuple[Frame, list[list[float]] | None] | None = None
    ) -> GroundingResult:
        """The result of `request`; `scene`: its `_scene_input`, when read already."""
        if request.scene_key != self._key:
            self._key = None
            frame, boxes = scene or _scene_input(request)
            self.grounder.load(frame, boxes)
            self._key = request.scene_key
        return self.grounder.query(request.query, request.exclude, request.combine)


def _exclude(value: Any) -> tuple[tuple[float, float, float, float], ...]:
    boxes = []
    for box in value or ():
        if not isinstance(box, list | tuple) or len(box) != 4:
            raise GroundingError(f"exclude holds [x1, y1, x2, y2] boxes, got {box!r}.")
        try:
            x1, y1, x2, y2 = (float(v) for v in box)
        except (TypeError, ValueError) as exc:
            raise GroundingError(f"exclude box {box!r} is not four numbers.") from exc
        if not all(math.isfinite(v) for v in (x1, y1, x2, y2)) or x2 <= x1 or y2 <= y1:
            raise GroundingError(f"exclude box {box!r} needs x2 > x1 and y2 > y1.")
        boxes.append((x1, y1, x2, y2))
    return tuple(boxes)


def request_from_json(line: str, proposals: str = "segment", combine: str = "noisy-or") -> Request:
    """A Request from one --batch line: {"scene": DIR} or {"seed": N, "objects": K}, "query",
    optional "proposals", "combine" (else the arguments), "exclude"."""
    try:
        obj = json.loads(line)
    except json.JSONDecodeError as exc:
        raise GroundingError(f"the line is not valid JSON ({exc.msg}).") from exc
    if not isinstance(obj, dict):
        raise GroundingError("the line must be a JSON object with a query and a scene or seed.")
    unknown = set(obj) - {"scene", "seed", "objects", "query", "proposals", "combine", "exclude"}
    if unknown:
        raise GroundingError(f"unknown request field(s) {', '.join(sorted(unknown))}.")
    query = obj.get("query")
    if not isinstance(query, str):
        raise GroundingError('the request needs a "query" string.')
    seed, objects = obj.get("seed"), obj.get("objects", 8)
    if "objects" in obj and seed is None:
        raise GroundingError('"objects" goes with "seed": a scene folder has its own objects.')
    for name, value in (("seed", seed), ("objects", objects)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, int)):
            raise GroundingError(f'"{name}" must be an integer, got {value!r}.')
    scene = obj.get("scene")
    if scene is not None and not isinstance(scene, str):
        raise GroundingError(f'"scene" must be a folder path, got {scene!r}.')
    return Request(
        query=query,
        scene=Path(scene) if scene is not None else None,
        seed=seed,
        objects=objects,
        proposals=obj.get("proposals", proposals),
        combine=obj.get("combine", combine),
        exclude=_exclude(obj.get("exclude")),
    )


def _one_line(exc: BaseException) -> str:
    """An exception as one line: bad input as the CLI words it, anything else with its type."""
    from app.cli import one_line, user_errors

    if isinstance(exc, user_errors()):
        return one_line(exc)
    return f"it could not be answered ({type(exc).__name__}: {' '.join(str(exc).split())})"


def to_json_line(answer: dict) -> str:
    """One JSON line; GroundingError if the answer holds a number that is not finite (JSON
    has no NaN)."""
    try:
        return json.dumps(answer, allow_nan=False)
    except ValueError as exc:
        raise GroundingError("the answer holds a number that is not finite.") from exc


def run_batch(
    lines: Iterable[str | bytes],
    session: Session,
    proposals: str = "segment",
    combine: str = "noisy-or",
) -> Iterator[str]:
    """One JSON line, the result or {"error": ...}, per non-blank line, in order: whatever goes
    wrong in a line (bad JSON, a line that is not UTF-8, a broken scene) is that line's error
    and the batch goes on."""
    for number, line in enumerate(lines, start=1):
        try:
            # Read as every text input is: no control characters or escape sequences (raw
            # ones would not be JSON; escaped ones in the query are removed by check_query).
            text = clean_text(line.decode("utf-8") if isinstance(line, bytes) else line)
            if not text.strip():
                continue
            yield to_json_line(
                session.answer(request_from_json(text, proposals, combine)).to_json()
            )
        except UnicodeDecodeError:
            yield json.dumps({"error": f"line {number}: the line is not UTF-8 text."})
        except Exception as exc:  # a bad line never stops the batch (CONTRACT.md)
            yield json.dumps({"error": f"line {number}: {_one_line(exc)}"})


def plain_answer(result: GroundingResult) -> str:
    """A short human-readable answer."""
    target = result.target
    if target is None:
        seen = sorted({c.caption for c in result.candidates if c.caption})
        tail = f" I can see: {', '.join(seen)}." if seen else ""
        missing = ", ".join(result.fit.unsupported)
        why = f" (nothing bears: {missing})" if missing else ""
        if any(not w.isascii() for w in result.fit.unsupported):
            why += "; only English is understood"
        return f'"{result.query}": nothing in the scene fits{why}.{tail}' + _capped(result)
    box = ", ".join(f"{v:.0f}" for v in target.box)
    where = ""
    if target.centroid is not None:
        where = " at (" + ", ".join(f"{v:.3f}" for v in target.centroid) + ") m"
    runners = sum(c.relevant for c in result.candidates) - 1
    return (
        f'"{result.query}": the {target.caption or "object"} in box [{box}]{where}, '
        f"score {target.score:.3f} ({runners} other relevant candidate(s); "
        f"load {result.timing_ms['load']:.0f} ms, query {result.timing_ms['query']:.0f} ms)"
        + _capped(result)
    )


def _capped(result: GroundingResult) -> str:
    """What the answer adds when perception stopped at a cap (the proposals may be short)."""
    return f" Proposals capped: {result.capped}." if result.capped else ""


def _batch_lines(path: Path) -> Iterable[bytes]:
    """The batch's lines as bytes (each decoded on its own, so one bad line is one error); a
    missing file or a folder is refused here, before anything is read."""
    if str(path) == "-":
        return sys.stdin.buffer
    if path.is_dir():
        raise GroundingError(f"batch file {path} is a folder; give a .jsonl file.")
    if not path.is_file():
        raise GroundingError(f"batch file {path} does not exist.")
    return _file_lines(path)


def _file_lines(path: Path) -> Iterator[bytes]:
    with path.open("rb") as lines:
        yield from lines


def _session(weights: Path) -> Session:
    """A Session over the networks of `weights`: torch loads here (seconds), after the input
    was checked."""
    import torch

    from grounding import Grounder, build_models

    torch.set_num_threads(TORCH_THREADS)
    return Session(Grounder(build_models(weights)))


def ground(cfg: GroundConfig, out: TextIO) -> int:
    """Answer every request (or --batch line) and write the answers to `out`, one per line.
    Each request's scene is read (and refused when bad) before the networks are built."""
    if cfg.batch is not None:
        lines = _batch_lines(cfg.batch)
        session = _session(cfg.weights)
        for answer in run_batch(lines, session, cfg.proposals, cfg.combine):
            out.write(answer + "\n")
            out.flush()
        return 0
    scenes = [_scene_input(request) for request in cfg.requests]
    session = _session(cfg.weights)
    for request, scene in zip(cfg.requests, scenes, strict=True):
        result = session.answer(request, scene)
        if cfg.plot is not None:
            from grounding import plot_clustering

            analysis = session.grounder.analyse(request.query, request.exclude)
            title = f'"{request.query}"' + ("" if result.target else " (nothing fits)")
            try:
                plot_clustering(analysis, session.grounder.scene.captions, cfg.plot, title)
            except OSError as exc:
                raise GroundingError(
                    f"cannot write the plot to {cfg.plot}: {exc.strerror or exc}."
                ) from None
        out.write((to_json_line(result.to_json()) if cfg.as_json else plain_answer(result)) + "\n")
    return 0


def check_plot_path(path: Path) -> None:
    """GroundingError unless a PNG can be written at path (checked before any work is done):
    not a folder, in an existing folder that we may write to."""
    if path.is_dir():
        raise GroundingError(f"--plot {path} is a folder; give a file name such as plot.png.")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise GroundingError(f"--plot {path}: folder {parent} does not exist.")
    if not os.access(parent, os.W_OK | os.X_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise GroundingError(f"--plot {path}: that place is not writable.")


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "ground",
        help="find the object a referring expression means",
        description="Grounds a referring expression: stage-1 captioner, relevancy clustering, "
        "stage-2 spatial model. Prints a short answer, or the JSON result with --json; "
        '--batch FILE.jsonl answers one request per line ({"scene": DIR} or {"seed": N, '
        '"objects": K}, "query", optional "proposals", "combine", "exclude").',
    )
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--scene", metavar="DIR", help="scene folder (rgb.png, depth.png, ...)")
    source.add_argument("--seed", type=int, help="render simulated scene N in memory")
    source.add_argument(
        "--batch", metavar="FILE.jsonl", help="requests, one JSON per line (- = stdin)"
    )
    parser.add_argument("--objects", type=int, help="objects for --seed, 1-30 (8)")
    parser.add_argument("--query", help="the referring expression, e.g. 'the red cup'")
    parser.add_argument(
        "--proposals",
        choices=PROPOSALS,
        default="segment",
        help="segment: found in the RGB-D image (default); gt: scene.json",
    )
    parser.add_argument(
        "--combine",
        choices=COMBINES,
        default="noisy-or",
        help="how stage-2 pair scores combine per target (noisy-or)",
    )
    parser.add_argument("--json", action="store_true", help="print the JSON result")
    parser.add_argument("--plot", metavar="FILE.png", help="write the relevancy-clustering plot")
    parser.add_argument(
        "--weights",
        metavar="FILE",
        default=str(DEFAULT_WEIGHTS),
        help="network weights (the shipped ones)",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    common = {
        "proposals": args.proposals,
        "combine": args.combine,
        "weights": Path(args.weights),
        "as_json": args.json,
        "plot": Path(args.plot) if args.plot else None,
    }
    if args.objects is not None and args.seed is None:
        raise GroundingError(
            "--objects goes with --seed: a --scene folder or --batch line has its own objects."
        )
    if args.batch is not None:
        if args.query is not None:
            raise GroundingError("--batch takes its queries from the file; drop --query.")
        return ground(GroundConfig(batch=Path(args.batch), **common), sys.stdout)
    if args.query is None:
        raise GroundingError("--query TEXT is required with --scene or --seed.")
    request = Request(
        query=args.query,
        scene=Path(args.scene) if args.scene is not None else None,
        seed=args.seed,
        objects=8 if args.objects is None else args.objects,
        proposals=args.proposals,
        combine=args.combine,
    )
    return ground(GroundConfig(requests=(request,), **common), sys.stdout)
