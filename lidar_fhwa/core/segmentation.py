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
from .errors import ConfigError, CoreError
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
    """Background models plus clustering plus boxes, for the frames of one or more sensors.

    Each sensor has its own background model: a merged frame's points meet the scan surface
    of the sensor that took them. (Binned on the first sensor's surface, a third of a
    two-HAP station frame fell outside its elevation bands, and 30-50 % of a truck's points
    went to the background.)
    """

    def __init__(self, config: SegmentationConfig | None = None,
                 backgrounds: Sequence[BackgroundModel] = ()) -> None:
        """Start with ``backgrounds`` (a site's saved models, by sensor) or empty ones.

        A sensor with no model given starts an empty one at its first frame.
        """
        self.config = config or SegmentationConfig()
        self.backgrounds = list(backgrounds)

    def background(self, sensor: int) -> BackgroundModel:
        """The background model of sensor ``sensor``, started empty if it had none."""
        while len(self.backgrounds) <= sensor:
            self.backgrounds.append(BackgroundModel(self.config.background))
        return self.backgrounds[sensor]

    @property
    def frames_learned(self) -> int:
        """Frames the least taught of the sensors' background models has learned."""
        return min((model.frames_learned for model in self.backgrounds), default=0)

    def segment(
        self,
        stamp_ns: int,
        points: npt.NDArray[np.void],
        *,
        T_road_sensor: npt.NDArray[np.float64],
        sensor: npt.NDArray[np.uint8] | None = None,
        live_boxes: Sequence[OrientedBox] = (),
    ) -> Segmentation:
        """The detections of one frame.

        Args:
            stamp_ns: The frame's stamp [ns].
            points: The frame in the road frame (``POINT_DTYPE``, finite coordinates).
            T_road_sensor: (4, 4) pose of the sensor in the road frame, or (S, 4, 4) poses
                of the S sensors of a merged frame.
            sensor: (N,) index into ``T_road_sensor`` of the sensor each point came from,
                for a merged frame; None for one sensor (of several poses, the first:
                a cloud that does not say which sensor took each point).
            live_boxes: Boxes of the live tracks (their latest state): their points do not
                teach the background, and a cluster inside one is boxed along its heading.

        Raises:
            CoreError: On a malformed point array, or sensor indices that do not fit the
                poses.

        """
        poses = np.asarray(T_road_sensor, dtype=np.float64).reshape(-1, 4, 4)
        if sensor is None:
            poses = poses[:1]
        elif sensor.shape != (len(points),) or (sensor.size
                                                and int(sensor.max()) >= len(poses)):
            msg = (f'sensor indices of shape {sensor.shape!r} (largest '
                   f'{int(sensor.max()) if sensor.size else None}) do not fit {len(points)} '
                   f'points from {len(poses)} sensor pose(s)')
            raise CoreError(msg)
        xyz = np.empty((len(points), 3))
        for k, axis in enumerate(('x', 'y', 'z')):
            xyz[:, k] = points[axis]
        frozen = inside_boxes(xyz[:, :2], live_boxes, self.config.freeze_margin_m)
        warming_up = (min(self.background(k).frames_learned for k in range(len(poses)))
                      < self.config.warmup_frames)
        ring = points['ring'] if 'ring' in (points.dtype.names or ()) else None
        foreground = np.zeros(len(points), dtype=bool)
        for k, T in enumerate(poses):
            # Every sensor's model sees every frame, its points or none, so all learn alike.
            own = np.flatnonzero(sensor == k) if len(poses) > 1 else slice(None)
            foreground[own] = self.background(k).subtract(
                _in_sensor_frame(xyz[own], None if ring is None else ring[own], T),
                stamp_ns=stamp_ns, frozen=frozen[own])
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


def _in_sensor_frame(xyz: npt.NDArray[np.float64], ring: npt.NDArray[np.uint16] | None,
                     T_road_sensor: npt.NDArray[np.float64]) -> npt.NDArray[np.void]:
    """What the background reads: sensor-frame coordinates and the ring, nothing else."""
    in_sensor = (xyz - T_road_sensor[:3, 3]) @ T_road_sensor[:3, :3]
    at_sensor = np.empty(len(xyz), dtype=[('x', '<f4'), ('y', '<f4'), ('z', '<f4'),
                                          *((('ring', '<u2'),) if ring is not None else ())])
    for k, axis in enumerate(('x', 'y', 'z')):
        at_sensor[axis] = in_sensor[:, k]
    if ring is not None:
        at_sensor['ring'] = ring
    return at_sensor
