"""One frame from points to detections: background subtraction, clustering, box fitting.

The background model works on the sensor's own scan surface, so the road-frame points are
moved back into the sensor frame first (the rotation matters: a Livox tilted 45 degrees has
elevation bands only in its own frame). Points inside a live track's box do not teach the
background, so a vehicle standing in a queue stays foreground.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from .background import BackgroundConfig, BackgroundModel
from .boxes import BoxFitConfig, grown_to_least_size
from .clustering import ClusteringConfig, Rejected, cluster_points
from .errors import ConfigError
from .objects import Detection, OrientedBox


@dataclass(frozen=True)
class SegmentationConfig:
    """The three stages of a frame, and how live tracks protect their points.

    Attributes:
        background: Background model of the sensor.
        clustering: Clustering method and obstacle filter.
        boxes: Box fitting.
        freeze_margin_m: Live track boxes grown by this much keep their points from
            teaching the background [m].
        warmup_frames: Frames an empty background model learns before the first
            detection: until then every point is foreground, and the ground and the
            roadside would come out as objects. A model loaded from a site file has
            learned already and reports from its first frame.

    """

    background: BackgroundConfig = field(default_factory=BackgroundConfig)
    clustering: ClusteringConfig = field(default_factory=ClusteringConfig)
    boxes: BoxFitConfig = field(default_factory=BoxFitConfig)
    freeze_margin_m: float = 1.0
    warmup_frames: int = 10

    def __post_init__(self) -> None:
        """Check the values once."""
        if (isinstance(self.warmup_frames, bool) or not isinstance(self.warmup_frames, int)
                or self.warmup_frames < 0):
            msg = ('SegmentationConfig.warmup_frames must be an integer >= 0, got '
                   f'{self.warmup_frames!r}')
            raise ConfigError(msg)
        if not 0 <= self.freeze_margin_m <= 10:
            msg = ('SegmentationConfig.freeze_margin_m must be in [0, 10], got '
                   f'{self.freeze_margin_m!r}')
            raise ConfigError(msg)


@dataclass(frozen=True)
class Segmentation:
    """What one frame gave.

    Attributes:
        detections: The objects, largest first.
        foreground_points: Points the background model let through.
        rejected: Clusters the obstacle filter turned down, with the reason.
        warming_up: The background was still learning its first frames: no detections.

    """

    detections: tuple[Detection, ...]
    foreground_points: int
    rejected: tuple[Rejected, ...]
    warming_up: bool = False


def inside_boxes(xy: npt.NDArray[np.float64], boxes: Sequence[OrientedBox],
                 margin_m: float) -> npt.NDArray[np.bool_]:
    """(N,) True for points whose road x-y lies in any box grown by ``margin_m``."""
    inside = np.zeros(len(xy), dtype=bool)
    if not boxes or not len(xy):
        return inside
    # Each box tests only the points of the 1 m road-x bins it reaches (a bin to spare
    # either side), a slice of the points sorted by bin: a busy frame has 30 boxes over
    # 30,000 points. Bins fit int16, which numpy sorts by radix.
    bins = np.clip(np.floor(xy[:, 0]), -32000, 32000).astype(np.int16)
    order = np.argsort(bins, kind='stable')
    sorted_bins, x, y = bins[order], xy[order, 0], xy[order, 1]
    in_order = np.zeros(len(xy), dtype=bool)
    for box in boxes:
        c, s = np.cos(box.heading_rad), np.sin(box.heading_rad)
        reach = abs(c) * box.length_m / 2 + abs(s) * box.width_m / 2 + margin_m
        low = min(max(math.floor(box.center_x_m - reach) - 1, -32001), 32001)
        high = min(max(math.floor(box.center_x_m + reach) + 1, -32001), 32001)
        near = slice(np.searchsorted(sorted_bins, low, side='left'),
                     np.searchsorted(sorted_bins, high, side='right'))
        dx, dy = x[near] - box.center_x_m, y[near] - box.center_y_m
        along, across = dx * c + dy * s, -dx * s + dy * c
        in_order[near] |= ((np.abs(along) <= box.length_m / 2 + margin_m)
                           & (np.abs(across) <= box.width_m / 2 + margin_m))
    inside[order] = in_order
    return inside


class Segmenter:
    """Background model plus clustering plus boxes, for one sensor."""

    def __init__(self, config: SegmentationConfig | None = None,
                 background: BackgroundModel | None = None) -> None:
        """Start with ``background`` (a site's saved model) or an empty one."""
        self.config = config or SegmentationConfig()
        self.background = background or BackgroundModel(self.config.background)

    def segment(
        self,
        stamp_ns: int,
        points: npt.NDArray[np.void],
        *,
        T_road_sensor: npt.NDArray[np.float64],
        live_boxes: Sequence[OrientedBox] = (),
    ) -> Segmentation:
        """The detections of one frame.

        Args:
            stamp_ns: The frame's stamp [ns].
            points: The frame in the road frame (``POINT_DTYPE``, finite coordinates).
            T_road_sensor: (4, 4) pose of the sensor in the road frame.
            live_boxes: Boxes of the live tracks (their latest state): their points do not
                teach the background, and a cluster inside one is boxed along its heading.

        Raises:
            CoreError: On a malformed point array.

        """
        xyz = np.empty((len(points), 3))
        for k, axis in enumerate(('x', 'y', 'z')):
            xyz[:, k] = points[axis]
        in_sensor = (xyz - T_road_sensor[:3, 3]) @ T_road_sensor[:3, :3]
        # the background reads the sensor-frame coordinates and the ring, nothing else
        kept = [name for name in ('ring',) if name in (points.dtype.names or ())]
        at_sensor = np.empty(len(points), dtype=[*((axis, points.dtype[axis]) for axis in 'xyz'),
                                                 *((name, points.dtype[name]) for name in kept)])
        for k, axis in enumerate(('x', 'y', 'z')):
            at_sensor[axis] = in_sensor[:, k]
        for name in kept:
            at_sensor[name] = points[name]
        frozen = inside_boxes(xyz[:, :2], live_boxes, self.config.freeze_margin_m)
        warming_up = self.background.frames_learned < self.config.warmup_frames
        foreground = self.background.subtract(at_sensor, stamp_ns=stamp_ns, frozen=frozen)
        selected = np.flatnonzero(foreground)
        if warming_up:
            return Segmentation((), int(selected.size), (), warming_up=True)
        result = cluster_points(xyz[selected], self.config.clustering, self.config.boxes,
                                live_boxes)
        detections = tuple(
            Detection(stamp_ns, grown_to_least_size(outline, self.config.boxes),
                      points.take(selected[idx]))  # take: 10x a structured fancy index
            for idx, outline in zip(result.clusters, result.outlines, strict=True))
        return Segmentation(detections, int(selected.size), result.rejected)
