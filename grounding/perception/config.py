"""Thresholds of the proposal pipeline, in one place."""

from __future__ import annotations

from dataclasses import dataclass

from grounding.errors import GroundingError


@dataclass(frozen=True)
class PerceptionConfig:
    """Proposal thresholds (metres unless named otherwise); the defaults are the demo's."""

    # Depth readings outside this range are no reading (Kinect v1 works from about 0.5 m).
    min_depth: float = 0.2
    max_depth: float = 4.0
    # RANSAC on every `plane_stride`-th pixel in each direction: on the full 200k-point cloud
    # it costs 134 ms (reference/probes.md); on this 1/36 subsample about 2 ms, and the fitted
    # plane is as level and as high as with a 1/16 one (within 0.1 mm, 0.01 degree).
    plane_stride: int = 6
    plane_distance: float = 0.008
    plane_iterations: int = 100
    # The table's normal lies within this angle of world up; up to `plane_attempts` planes are
    # tried, largest first, and the largest is used when none is level.
    plane_max_tilt_deg: float = 30.0
    plane_attempts: int = 3
    # Pixels higher than this above the plane belong to objects, and higher than noise_sigmas
    # times the table's own height noise at their depth (segment.table_noise, estimated from the
    # plane-fit pixels within noise_band of the plane): a real sensor's noise lifts table pixels.
    min_height: float = 0.004
    noise_sigmas: float = 3.0
    noise_band: float = 0.024
    # Neighbouring pixels belong together when their depths differ by less than
    # depth_jump + depth_jump_per_m * depth, their chromaticities rgb / (r + g + b) by less than
    # color_jump (L1) and their brightness by less than the factor brightness_jump.
    depth_jump: float = 0.008
    depth_jump_per_m: float = 0.012
    color_jump: float = 0.12
    brightness_jump: float = 2.5
    # Parts smaller than this (pixels) are ignored before merging (speckle); of the others at most
    # max_parts, the largest, are kept (clean frames have under 100, sensor-model frames under
    # 500), and merging stops after max_pair_tests pair tests (real frames need a few hundred):
    # caps that bound the time on any frame, reported in ProposalStats when reached.
    min_fragment: int = 10
    max_parts: int = 300
    max_pair_tests: int = 600
    # Parts are neighbours in the region adjacency graph when their pixels come this close
    # (pixels, in x and y): a piece of an object and the next one are often parted by a sliver
    # smaller than min_fragment or a missing reading at a depth edge.
    adjacency_px: int = 3
    # Two parts are one object (a cup and its inside, a mug and its handle) when their mean
    # chromaticities differ by less than merge_color, their points come within merge_gap, and
    # together they span at most merge_span_ratio * the larger one's span + merge_span_slack.
    # merge_gap was 2 cm for clean renders (the same proposals at 3 cm); a real sensor has no
    # reading on a cup's rim (the border of a depth jump), which leaves its inside and outside
    # 2.5 cm apart (sim/sensor.py d435, a black cup of scene 16).
    merge_color: float = 0.08
    merge_gap: float = 0.03
    merge_span_ratio: float = 1.15
    merge_span_slack: float = 0.02
    # Two same-coloured parts cut apart in the image by something nearer (an object split by
    # occlusion) are one object when their tops are within merge_top_difference and together
    # they span at most merge_hidden_span (the longest object of sim/objects.py is 0.26 m).
    merge_top_difference: float = 0.01
    merge_hidden_span: float = 0.28
    # Objects: at least min_area of visible surface (square metres, seen face-on; about half
    # the smallest half-visible object in our scenes, a 45 mm ball), top at most max_height above
    # the table, footprint at most max_footprint across, and lowest point within support_height
    # of the table unless its lower edge is hidden behind something nearer. The tallest object
    # of sim/objects.py is a 0.25 m bottle (+5 %); the arm's visible links reach 0.36 m.
    min_area: float = 4e-4
    # Slivers along silhouettes: parts whose pixel count is less than min_thickness times the
    # longer side of their box (pixels) are dropped.
    min_thickness: float = 3.0
    max_height: float = 0.30
    max_footprint: float = 0.40
    support_height: float = 0.03
    # ... or within support_height + support_unmeasured where the rows below its lower edge have
    # no reading: a real sensor loses a silhouette's border, and on a round object the lost rim
    # spans height (a 9 cm ball's lowest reading: 2.1 cm clean, 3.0 to 3.5 cm on sensor models).
    support_unmeasured: float = 0.02
    # Pixels without a depth reading next to an object, of its colour, are its own up to this
    # far out (perception/border.py; sensors lose 1 to 3 px of a silhouette); 0: not at all.
    border_px: int = 3
    # Colour balance (perception/colour.py): the table's median colour in every frame the
    # networks were trained on (sim/world.py's light wood under sim/camera.py's light: 175, 137,
    # 100 in each of the seed-1000 test images), read from the pixels within table_band of the
    # plane when they are at least min_table_fraction of the frame; gains beyond max_gain
    # either way are not applied. None: colours are read as the camera gives them.
    table_colour: tuple[float, float, float] | None = (175.0, 137.0, 100.0)
    table_band: float = 0.005
    min_table_fraction: float = 0.05
    max_gain: float = 2.0

    def __post_init__(self) -> None:
        if not 0 < self.min_depth < self.max_depth:
            raise GroundingError(
                f"depth range {self.min_depth}..{self.max_depth} m is invalid: need 0 < min < max."
            )
        if not 0 < self.min_height < self.max_height:
            raise GroundingError(
                f"height range {self.min_height}..{self.max_height} m is invalid: "
                "need 0 < min < max."
            )
        counts = {
            "plane_stride": self.plane_stride,
            "plane_iterations": self.plane_iterations,
            "plane_attempts": self.plane_attempts,
            "min_fragment": self.min_fragment,
            "max_parts": self.max_parts,
            "max_pair_tests": self.max_pair_tests,
            "adjacency_px": self.adjacency_px,
        }
        for name, count in counts.items():
            if count < 1:
                raise GroundingError(f"{name} must be an integer >= 1, got {count}.")
        positive = {
            "plane_distance": self.plane_distance,
            "noise_sigmas": self.noise_sigmas,
            "noise_band": self.noise_band,
            "depth_jump": self.depth_jump,
            "color_jump": self.color_jump,
            "merge_color": self.merge_color,
            "merge_gap": self.merge_gap,
            "merge_top_difference": self.merge_top_difference,
            "merge_hidden_span": self.merge_hidden_span,
            "min_area": self.min_area,
            "min_thickness": self.min_thickness,
            "max_footprint": self.max_footprint,
            "support_height": self.support_height,
            "table_band": self.table_band,
            "min_table_fraction": self.min_table_fraction,
        }
        for name, value in positive.items():
            if not value > 0:
                raise GroundingError(f"{name} must be > 0, got {value}.")
        if not 0 < self.plane_max_tilt_deg < 90:
            raise GroundingError(
                f"plane_max_tilt_deg must be between 0 and 90, got {self.plane_max_tilt_deg}."
            )
        if self.depth_jump_per_m < 0 or self.merge_span_slack < 0 or self.support_unmeasured < 0:
            raise GroundingError(
                "depth_jump_per_m, merge_span_slack and support_unmeasured must be >= 0."
            )
        if self.table_colour is not None and not all(0 < c <= 255 for c in self.table_colour):
            raise GroundingError(
                f"table_colour must be 3 values in (0, 255], got {self.table_colour}."
            )
        if self.border_px < 0:
            raise GroundingError(f"border_px must be >= 0, got {self.border_px}.")
        if self.max_gain < 1:
            raise GroundingError(f"max_gain must be >= 1, got {self.max_gain}.")
        if self.brightness_jump <= 1 or self.merge_span_ratio < 1:
            raise GroundingError("brightness_jump must be > 1 and merge_span_ratio >= 1.")
