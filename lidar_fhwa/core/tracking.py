"""SORT for roadside vehicles: one track per vehicle, however much of it each frame shows.

Method step 4 (DESIGN.md): a constant-velocity Kalman filter (filterpy) per vehicle, the
Hungarian algorithm (``scipy.optimize.linear_sum_assignment``) with gates, and tracks that
coast through occlusions. Where a centroid SORT goes wrong beside a road, and what this does:

* **The box centre is not the vehicle's centre.** A side sensor sees a vehicle's far end
  last on the way in and loses it first on the way out (a car at 60 m shows up to 2 m
  short), and an occluder can cut off either end, so the centre of the box moves at half
  the vehicle's speed while it comes into view. Each track keeps the longest extent seen
  (``length_m``) and filters the centre of that *full* box, measured from one anchor end:
  while the track is young, the end in no nearer object's shadow, the one nearer the
  sensor if both are; later, the end that agrees with the prediction. When the extent
  grows, the state moves with the growing end, so the anchor stays put and the velocity is
  not disturbed. Across the road the anchor is the side facing the sensor. Ends are
  measured along road x (the direction of travel by the road frame's definition), and
  moved to the mean time of the detection's points (a sweep scans a passing truck's
  ends tens of milliseconds apart).
* **Gates scale with the vehicle.** The along-road innovation is edge to edge, a detection
  inside the predicted full box is admissible whatever its size (a middle piece then
  measures only the lateral position), and both gates widen with the filter's uncertainty
  (a young track of unknown speed, a track that coasted), up to caps that keep lanes apart.
* **A truck is one track, a queue is not.** Pieces inside one track's predicted box are
  joined before assignment; a piece left over that continues a matched track nose to tail
  in its lane (within ``merge_gap_m``, or ``merge_hidden_gap_m`` where the gap lies in the
  nearer piece's shadow) is joined after it, while that track moves or its length is not
  yet known (in a standing queue the neighbour is another vehicle); new pieces that touch
  or hide the gap between them are born as one track; two tracks that move rigidly nose
  to tail are merged. A detection that covers two confirmed tracks apart nose to tail (a
  queue the clustering joined) is cut between them. Two cars side by side fail the lane
  test (``merge_across_m``) and stay two.
* **Finishing counts frames missed, never time standing.** A stopped truck is one live
  track for as long as it is detected. A confirmed track is finished once it has missed
  more than ``max_missed_frames`` frames in a row in plain view (frames in which nearer
  detections hide its predicted box count only towards ``max_hidden_frames``), or when its
  centre leaves the region of interest.

Time: each detection is taken at its frame stamp plus the mean time offset of its points (a
VLP-32C sweep takes 0.1 s); dt comes from those times, never from an assumed period.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields, replace
from enum import Enum, IntEnum

import numpy as np
import numpy.typing as npt
from filterpy.kalman import KalmanFilter  # type: ignore[import-untyped]
from scipy.optimize import linear_sum_assignment

from .errors import ConfigError, CoreError
from .objects import DENSE_FRAME_SHARE, Detection, OrientedBox, spread_frames

FloatArray = npt.NDArray[np.float64]

LOW, BOTH, HIGH = -1, 0, 1
"""Anchor of a measurement: the low end in road x, the whole box, the high end."""
ESTABLISHED_SIGMA_MPS = 1.5
"""A track coasts behind an occluder only if its speed was this certain at its last hit."""
SHADOW_STEP_M = 0.5
"""How far beyond an edge to look for a nearer object's shadow [m]."""
SHADOW_MARGIN_RAD = math.radians(0.5)


class TrackState(IntEnum):
    """Track states, numbered as ``lidar_fhwa_msgs/Track`` numbers them."""

    TENTATIVE = 0
    CONFIRMED = 1
    LOST = 2
    FINISHED = 3


class FinishReason(Enum):
    """Why a track was finished."""

    LOST = 'lost'
    LEFT_ROI = 'left_roi'
    END_OF_STREAM = 'end_of_stream'


@dataclass(frozen=True)
class TrackerConfig:
    """Tracking parameters (defaults for a VLP-32C at 10 Hz beside the road).

    Attributes:
        min_hits: Matched frames that confirm a track; tentative tracks are never vehicles.
        max_missed_frames: Missed frames in a row in plain view that a confirmed track
            survives, coasting on its prediction.
        max_hidden_frames: Missed frames in a row that it survives while nearer detections
            hide its predicted box (once its speed is known: ``2 * min_hits`` hits).
        max_missed_tentative_frames: A tentative track is dropped after more misses.
        gate_along_m, gate_across_m: Gate half-widths along and across the track's axis,
            to which ``gate_sigmas`` standard deviations of the prediction are added [m].
        max_gate_along_m, max_gate_across_m: Caps of the gates; keep the across cap under
            half a lane width [m].
        inside_margin_m: A detection inside the predicted full box grown by this is always
            admissible, and pieces inside one track's box are joined [m].
        edge_tolerance_m: An edge this close to the predicted one is that edge [m].
        complete_tolerance_m: A detection this close to the track's length shows the whole
            vehicle: its centre is measured, not an edge [m].
        merge_gap_m: Pieces this close nose to tail in one lane are one vehicle (a drawbar
            trailer leaves up to about 2.6 m between bodies) [m].
        merge_hidden_gap_m: The same when the facing end of the farther piece lies in the
            nearer one's shadow (the gap itself is not seen: a trailer behind its cab far
            away) [m].
        merge_across_m: Largest lateral offset between pieces of one vehicle; well under a
            lane width (3.5 m), so cars side by side stay apart [m].
        merge_frames: Frames two tracks must move together before they merge; also the
            complete views after which a standing track's extent is known.
        merge_min_speed_mps: Tracks merge only while both move this fast: standing nose to
            tail proves nothing (a queue).
        merge_speed_tolerance_mps: Largest speed difference of tracks that move together.
        merge_gap_change_m: Largest change of their gap over ``merge_frames`` (rigid) [m].
        max_speed_mps: The initial along-road speed uncertainty is half of this [m/s].
        lateral_speed_sigma_mps: Initial across-road speed uncertainty [m/s].
        max_lateral_speed_mps: The filter's across-road speed is held within this: a lane
            change is about 1 m/s [m/s].
        accel_sigma_along_mps2, accel_sigma_across_mps2: White-noise acceleration of the
            constant-velocity model [m/s^2].
        measurement_sigma_along_m, measurement_sigma_across_m: Measurement noise [m].
        heading_min_speed_mps: Above this speed along road x the reported heading turns to
            the direction of travel (0 or pi) [m/s].
        min_hits_without_pass: A finished track that never crossed x = 0 while seen is a
            vehicle only with this many hits. Shorter ones are, beside a busy road, pieces
            of vehicles glimpsed between nearer ones whose own tracks count them, and a
            pass extrapolated from a few frames is a guess; they are counted as dropped
            fragments.
        duplicate_pass_s, duplicate_across_m, duplicate_speed_mps: A longer track that
            never crossed x = 0 while seen, whose extrapolated pass lies within
            ``duplicate_pass_s`` of a pass that another track saw, within
            ``duplicate_across_m`` across and ``duplicate_speed_mps`` in speed, and that lay
            inside that track's full box whenever both were seen, was that vehicle seen in
            pieces (a far lane's truck glimpsed between nearer ones before or after its own
            track took it): counted as a fragment, not reported. One whose
            pass is still ahead is held until it is past [s, m, m/s]. On the simulated
            heavy-occlusion runs, 5 of the 6 doubled vehicles of one seed and 1 of its 60
            hits had extrapolated passes; the rule drops 1 of the 10 doubled vehicles of
            three seeds (3 without the full-box test, which also dropped a truck that a car
            tailgated at 1.5 s).
        piece_share: A track that ends with this share of its frames inside the full box
            of a vehicle tracked longer, in its lane, was a piece of it (see
            ``Tracker._merged_as_piece``).
        reid_window_s: A confirmed track lost as above waits this long (state lost) for
            its vehicle to come back before it is finished: a young track that appears
            inside its predicted box, at its speed, continues it under its id (a vehicle
            hidden for seconds behind a truck nearer the sensor that a shadow test missed)
            [s]. 0 finishes at once.
        reid_accel_mps2: Speed change allowed while unseen: the box that takes a returning
            vehicle grows at each end by ``edge_tolerance_m``, ``gate_sigmas`` times its
            speed's uncertainty times the time unseen, and half this times that time
            squared [m/s^2].
        max_width_m: Widest a track's box grows across the road: no vehicle is wider
            (2.6 m), and a box grown over two lanes by a stray piece would swallow the
            vehicles of both [m].
        roi_x_m, roi_y_m: Region of interest, (min, max) road x and y [m]: detections
            outside are ignored; tracks whose centre leaves it are finished.
        sensor_xy_m: Road x-y of the sensor [m].
        end_fit_frames: Frames at each end of a finished track fitted by a line to place its
            first and last positions for the mean velocity.
        carry_centres: Beyond the frames that showed a vehicle whole, place each frame's
            centre from the end nearest the centres placed last, frame by frame (the
            inspection station, whose view is shorter than a truck pulling away from a stop),
            not from one line through those frames' ends. Off on the roadside: on its
            scenarios frame by frame lost one of 181 vehicles of ``heavy_occlusion`` and
            moved two seeds' speed p95 up (0.41 to 0.48, 0.08 to 0.11 m/s).

    """

    min_hits: int = 3
    max_missed_frames: int = 10
    max_hidden_frames: int = 50
    max_missed_tentative_frames: int = 1
    gate_along_m: float = 2.0
    gate_across_m: float = 1.0
    gate_sigmas: float = 3.0
    max_gate_along_m: float = 10.0
    max_gate_across_m: float = 1.5
    inside_margin_m: float = 0.5
    edge_tolerance_m: float = 1.0
    complete_tolerance_m: float = 0.5
    merge_gap_m: float = 2.5
    merge_hidden_gap_m: float = 4.0
    merge_across_m: float = 1.0
    merge_frames: int = 10
    merge_min_speed_mps: float = 2.0
    merge_speed_tolerance_mps: float = 1.0
    merge_gap_change_m: float = 0.5
    max_speed_mps: float = 45.0
    lateral_speed_sigma_mps: float = 1.0
    max_lateral_speed_mps: float = 1.5
    accel_sigma_along_mps2: float = 3.0
    accel_sigma_across_mps2: float = 1.0
    measurement_sigma_along_m: float = 0.3
    measurement_sigma_across_m: float = 0.2
    heading_min_speed_mps: float = 1.0
    min_hits_without_pass: int = 10
    duplicate_pass_s: float = 1.5
    duplicate_across_m: float = 1.5
    duplicate_speed_mps: float = 2.0
    piece_share: float = 0.8
    reid_window_s: float = 3.0
    reid_accel_mps2: float = 1.0
    max_width_m: float = 3.0
    roi_x_m: tuple[float, float] = (-100.0, 100.0)
    roi_y_m: tuple[float, float] = (-50.0, 50.0)
    sensor_xy_m: tuple[float, float] = (0.0, 0.0)
    end_fit_frames: int = 5
    carry_centres: bool = False

    def __post_init__(self) -> None:
        """Check every value once, naming the field."""
        counts = ('min_hits', 'merge_frames', 'end_fit_frames')
        integers = ('max_missed_frames', 'max_hidden_frames', 'max_missed_tentative_frames',
                    'min_hits_without_pass')
        positive = ('gate_along_m', 'gate_across_m', 'max_gate_along_m', 'max_gate_across_m',
                    'merge_across_m', 'max_speed_mps', 'max_width_m', 'max_lateral_speed_mps',
                    'lateral_speed_sigma_mps',
                    'accel_sigma_along_mps2', 'accel_sigma_across_mps2',
                    'measurement_sigma_along_m', 'measurement_sigma_across_m')
        for name in counts + integers:
            value = getattr(self, name)
            low = 1 if name in counts else 0
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                msg = f'TrackerConfig.{name} must be an integer >= {low}, got {value!r}'
                raise ConfigError(msg)
        for name in (f.name for f in fields(self)):
            value = getattr(self, name)
            if name in counts + integers or isinstance(value, tuple):
                continue
            if not math.isfinite(value) or value < 0 or (name in positive and value == 0):
                kind = 'positive' if name in positive else 'non-negative'
                msg = f'TrackerConfig.{name} must be finite and {kind}, got {value!r}'
                raise ConfigError(msg)
        for name in ('roi_x_m', 'roi_y_m', 'sensor_xy_m'):
            pair = tuple(getattr(self, name))
            if len(pair) != 2 or not all(math.isfinite(v) for v in pair) or (
                    name != 'sensor_xy_m' and not pair[0] < pair[1]):
                msg = f'TrackerConfig.{name} must be two finite values (min < max), got {pair!r}'
                raise ConfigError(msg)


@dataclass(frozen=True)
class TrackSnapshot:
    """One track at one frame: what ``lidar_fhwa_msgs/Track`` carries.

    Attributes:
        track_id: Unique within a run (counts up from 1).
        state: Tentative, confirmed, lost, or finished (in the frame it finished).
        stamp_ns: The frame's stamp [ns].
        box: Filtered full box: centre, longest length and width seen, heading along the
            direction of travel once it moves, z extent seen.
        velocity_mps: Filtered (vx, vy), road frame [m/s].
        age_frames, hits, missed_frames: Frames since birth, matched frames, consecutive
            frames without a match.

    """

    track_id: int
    state: TrackState
    stamp_ns: int
    box: OrientedBox
    velocity_mps: tuple[float, float]
    age_frames: int
    hits: int
    missed_frames: int


@dataclass(frozen=True)
class VehicleTrack:
    """A finished track, one vehicle: what ``lidar_fhwa_msgs/VehicleObservation`` carries.

    Attributes:
        track_id: Unique within a run.
        detections: One per matched frame, oldest first; the pieces of the vehicle in one
            frame (cab and trailer) joined, points in the road frame.
        measured_ns: (N,) int64 when each detection was measured: stamp plus the mean time
            offset of its points [ns].
        measures_motion: (N,) whether that centre was placed from an end of the vehicle
            seen, not from the edge of a nearer one's shadow: the speed fits use these.
        centres_m: (N, 2) road x-y of the full box's centre at each detection, placed from
            its anchor edge with the final length: a per-frame motion prior [m].
        velocity_mps: Mean (vx, vy): the centre's displacement between the first and the
            last measurement (each placed by a line through ``end_fit_frames`` centres)
            over the time between them [m/s].
        pass_time_ns: When the centre crossed road x = 0, interpolated between the frames
            either side; if it never crossed, extrapolated with the mean velocity from the
            frame nearest x = 0 (and ``pass_time_extrapolated`` is set) [ns].
        pass_time_extrapolated: The track never crossed x = 0.
        direction: +1 or -1, the sign of the mean vx (+1 for one that never moved).
        lateral_offset_m: Mean road y of the centre [m].
        length_m, width_m, height_m: Largest extents seen [m].
        age_frames: Frames from birth to finish.
        finish_reason: Lost too long, left the region of interest, or end of stream.

    """

    track_id: int
    detections: tuple[Detection, ...] = field(repr=False)
    measured_ns: npt.NDArray[np.int64] = field(repr=False)
    centres_m: FloatArray = field(repr=False)
    measures_motion: npt.NDArray[np.bool_] = field(repr=False)
    velocity_mps: tuple[float, float]
    pass_time_ns: int
    pass_time_extrapolated: bool
    direction: int
    lateral_offset_m: float
    length_m: float
    width_m: float
    height_m: float
    age_frames: int
    finish_reason: FinishReason

    @property
    def t_first_ns(self) -> int:
        """Stamp of the first matched frame [ns]."""
        return self.detections[0].stamp_ns

    @property
    def t_last_ns(self) -> int:
        """Stamp of the last matched frame [ns]."""
        return self.detections[-1].stamp_ns

    @property
    def speed_mps(self) -> float:
        """Magnitude of the mean velocity [m/s]."""
        return math.hypot(*self.velocity_mps)

    @property
    def hits(self) -> int:
        """Frames the vehicle was matched in."""
        return len(self.detections)

    def speed_at_pass_mps(self, window_s: float = 1.0) -> float:
        """Spot speed along the road as the centre crossed x = 0 [m/s].

        The slope of a line through the centres measured within ``window_s`` of the pass
        time (the three nearest if fewer): what a loop detector at the sensor would read,
        where the mean velocity of a vehicle that slowed or stopped in view would not.
        """
        usable = np.flatnonzero(self.measures_motion)
        t = (self.measured_ns[usable] - self.pass_time_ns).astype(np.float64) * 1e-9
        if t.size < 2:
            return self.speed_mps
        near = np.flatnonzero(np.abs(t) <= window_s)
        if near.size < 3:
            near = np.argsort(np.abs(t))[:3]
        if np.ptp(t[near]) <= 0:
            return self.speed_mps
        return float(abs(np.polyfit(t[near], self.centres_m[usable[near], 0], 1)[0]))

    def with_clouds_thinned(self, max_frames: int) -> VehicleTrack:
        """The same vehicle with the points of at most ``max_frames`` detections, spread
        evenly over those dense enough to register (``DENSE_FRAME_SHARE`` of the densest);
        the rest keep their stamp and box, with no points.

        A truck that stood 7.5 s at the station was seen in 230 frames, where its
        reconstruction registers 15: handed on whole, its observation held 14 M points
        (about 300 MB), took 4.3 s to publish, and at the end of a stream outlasted 12 s of
        waiting for its delivery. Its boxes, stamps and centres (the motion, the pass, the
        report's dimensions) stay whole.

        Raises:
            CoreError: If ``max_frames`` is below 1.

        """
        counts = np.array([d.point_count for d in self.detections])
        keep = set(spread_frames(counts, max_frames,
                                 max(1.0, DENSE_FRAME_SHARE * counts.max(initial=0))))
        if len(keep) == len(self.detections):
            return self
        return replace(self, detections=tuple(
            d if k in keep else replace(d, points=d.points[:0])
            for k, d in enumerate(self.detections)))


@dataclass(frozen=True)
class TrackerOutput:
    """What one frame produced.

    Attributes:
        stamp_ns: The frame's stamp [ns].
        tracks: Every live track after the frame (tentative ones too, so marked), and each
            track finished in this frame once more, with state ``FINISHED``.
        finished: The vehicles finished in this frame (confirmed tracks only).

    """

    stamp_ns: int
    tracks: tuple[TrackSnapshot, ...]
    finished: tuple[VehicleTrack, ...]


# --- geometry (along = road x, across = road y) ----------------------------------------------

@dataclass(frozen=True)
class _Extent:
    """Boxes on the road: their x interval (along) and their y interval (across) [m]."""

    lo: float
    hi: float
    y_lo: float
    y_hi: float

    @property
    def length(self) -> float:
        return self.hi - self.lo

    @property
    def width(self) -> float:
        return self.y_hi - self.y_lo

    def gap(self, other: _Extent) -> float:
        """Gap along x to ``other``, negative where they overlap [m]."""
        return max(self.lo - other.hi, other.lo - self.hi)

    def near(self, sensor_y: float) -> tuple[float, int]:
        """The side facing the sensor (seen whole from beside the road: the lateral
        anchor), and the sign from it towards the far side."""
        if abs(self.y_lo - sensor_y) <= abs(self.y_hi - sensor_y):
            return self.y_lo, 1
        return self.y_hi, -1

    def y_centre(self, sensor_y: float, width_m: float) -> float:
        """The y centre of a box ``width_m`` wide with this near side."""
        side, sign = self.near(sensor_y)
        return side + sign * width_m / 2

    def lane_offset(self, other: _Extent, sensor_y: float) -> float:
        """Lateral distance between the near sides of two boxes [m]."""
        return abs(self.near(sensor_y)[0] - other.near(sensor_y)[0])

    def same_lane(self, other: _Extent, sensor_y: float, across_m: float) -> bool:
        """Whether two boxes ride in one lane: near sides within ``across_m``, or the
        narrower lying at least half within the wider's width (a roof seen over a nearer
        vehicle has its near side well beyond the vehicle's)."""
        if self.lane_offset(other, sensor_y) <= across_m:
            return True
        overlap = min(self.y_hi, other.y_hi) - max(self.y_lo, other.y_lo)
        return overlap >= min(self.width, other.width) / 2


def _extent(detections: Sequence[Detection]) -> _Extent:
    bounds = [d.box.xy_bounds for d in detections]
    return _Extent(min(b[0] for b in bounds), max(b[1] for b in bounds),
                   min(b[2] for b in bounds), max(b[3] for b in bounds))


def _same_lane_pairs(boxes: Sequence[_Extent], sensor_y: float, across_m: float,
                     ) -> npt.NDArray[np.bool_]:
    """(N, N) :meth:`_Extent.same_lane` of every pair of ``boxes``, as arrays."""
    lo = np.array([b.y_lo for b in boxes])
    hi = np.array([b.y_hi for b in boxes])
    near = np.where(np.abs(lo - sensor_y) <= np.abs(hi - sensor_y), lo, hi)
    overlap = np.minimum(hi[:, None], hi[None, :]) - np.maximum(lo[:, None], lo[None, :])
    width = hi - lo
    return ((np.abs(near[:, None] - near[None, :]) <= across_m)
            | (overlap >= np.minimum(width[:, None], width[None, :]) / 2))


def _as_row(extent: _Extent) -> tuple[float, float, float, float]:
    return extent.lo, extent.hi, extent.y_lo, extent.y_hi


def _deskewed(detection: Detection, vx_mps: float) -> _Extent:
    """The detection's extent with its ends moved to the mean time of its points.

    A sweep takes 0.1 s: a truck passing at 15 m/s is scanned front and rear some 35 ms
    apart and looks half a metre too long (or short). Each end of the box moves as much as
    its extreme point does when every point is moved back by ``vx * time offset``.
    """
    extent = _extent([detection])
    points = detection.points
    if vx_mps == 0 or 'time' not in (points.dtype.names or ()) or points.shape[0] < 2:
        return extent
    x, t = points['x'].astype(np.float64), points['time'].astype(np.float64)
    moved = x - vx_mps * (t - t.mean())
    return _Extent(extent.lo + float(moved.min() - x.min()),
                   extent.hi + float(moved.max() - x.max()), extent.y_lo, extent.y_hi)


def _points_box(points: npt.NDArray[np.void]) -> OrientedBox:
    """The box of some points, aligned with road x."""
    x, y, z = (points[k].astype(np.float64) for k in ('x', 'y', 'z'))
    return OrientedBox((x.min() + x.max()) / 2, (y.min() + y.max()) / 2, x.max() - x.min(),
                       y.max() - y.min(), 0.0, z.min(), z.max())


def join_detections(detections: Sequence[Detection]) -> Detection:
    """The pieces of one vehicle in one frame as one detection.

    Its box spans every piece (aligned with road x); its points are all of theirs.

    Raises:
        CoreError: If there are none, or their stamps differ.

    """
    stamps = sorted({d.stamp_ns for d in detections})
    if len(stamps) != 1:
        msg = f'join_detections needs detections of one frame, got stamps {stamps!r}'
        raise CoreError(msg)
    if len(detections) == 1:
        return detections[0]
    e = _extent(detections)
    box = OrientedBox((e.lo + e.hi) / 2, (e.y_lo + e.y_hi) / 2, e.length, e.width, 0.0,
                      min(d.box.z_min_m for d in detections),
                      max(d.box.z_max_m for d in detections))
    return Detection(stamps[0], box, np.concatenate([d.points for d in detections]))


def _measured_ns(detection: Detection) -> int:
    """The detection's stamp plus the mean time offset of its points [ns]."""
    points = detection.points
    if 'time' not in (points.dtype.names or ()) or points.shape[0] == 0:
        return detection.stamp_ns
    offset = float(np.mean(points['time'].astype(np.float64)))
    return detection.stamp_ns + (round(offset * 1e9) if math.isfinite(offset) else 0)


class _Shadows:
    """What the detections of one frame hide from the sensor: bearing intervals and ranges."""

    def __init__(self, detections: Sequence[Detection], sensor_xy_m: tuple[float, float],
                 ) -> None:
        self.sensor = np.asarray(sensor_xy_m, dtype=np.float64)
        corners = np.array([d.box.corners() - self.sensor for d in detections]).reshape(-1, 4, 2)
        self.bearings = np.arctan2(corners[..., 1], corners[..., 0])  # (K, 4)
        self.ranges = np.hypot(corners[..., 0], corners[..., 1]).min(axis=1)  # (K,)

    def covers(self, xs: Sequence[float], y: float, exclude: Sequence[int] = ()) -> list[bool]:
        """Whether a detection nearer the sensor (not one in ``exclude``) hides each of the
        points (x, y), x in ``xs``."""
        dx, dy = np.asarray(xs, dtype=np.float64) - self.sensor[0], y - self.sensor[1]
        bearing, distance = np.arctan2(dy, dx), np.hypot(dx, dy)
        nearer = self.ranges[None, :] < distance[:, None] - SHADOW_STEP_M  # (P, K)
        nearer[:, list(exclude)] = False
        d = (self.bearings[None] - bearing[:, None, None] + math.pi) % (2 * math.pi) - math.pi
        spans = ((d.min(axis=2) - SHADOW_MARGIN_RAD <= 0.0)
                 & (0.0 <= d.max(axis=2) + SHADOW_MARGIN_RAD))
        return (spans & nearer).any(axis=1).tolist()

    def hidden_edges(self, extent: _Extent, exclude: Sequence[int]) -> tuple[bool, bool]:
        """Whether the low and the high end (in x) border a nearer object's shadow.

        Such an end is where the view of the vehicle stops, not where the vehicle does.
        """
        near = extent.near(float(self.sensor[1]))[0]
        low, high = self.covers((extent.lo - SHADOW_STEP_M, extent.hi + SHADOW_STEP_M), near,
                                exclude)
        return low, high

    def hides(self, extent: _Extent) -> bool:
        """Whether nearer detections hide two of a box's ends and middle."""
        near = extent.near(float(self.sensor[1]))[0]
        return sum(self.covers((extent.lo, (extent.lo + extent.hi) / 2, extent.hi), near)) >= 2


# --- one track --------------------------------------------------------------------------------

@dataclass(frozen=True)
class _Hit:
    """One matched frame as the track saw it."""

    detection: Detection
    measured_ns: int
    extent: _Extent
    anchor: int
    hidden: tuple[bool, bool]
    measured_x: bool = True
    measured_y: bool = True


@dataclass(frozen=True)
class _Match:
    """A gated pairing of a track and a group of detections."""

    cost: float
    anchor: int
    measure_x: bool
    measure_y: bool
    hidden: tuple[bool, bool]


def _outer_gates(config: TrackerConfig) -> tuple[float, float]:
    """Along and across [m]: a detection farther from a track's box than this is outside
    the largest gates, not that track (most pairs of a busy frame)."""
    return (max(config.max_gate_along_m, config.gate_along_m) + config.inside_margin_m,
            max(config.max_gate_across_m, config.gate_across_m) + config.inside_margin_m)


class _Track:
    """A live track: a filter over the centre of the full box, its size, and its hits.

    Vehicles are measured along road x, the direction of travel by the road frame's
    definition; the heading of a box fitted to a partial view can be far off, and a few
    degrees of it turn a 30 m truck's side into a metre of width.
    """

    def __init__(self, track_id: int, detection: Detection, hidden: tuple[bool, bool],
                 config: TrackerConfig) -> None:
        self.track_id, self.config = track_id, config
        e = _extent([detection])
        self.kf = KalmanFilter(dim_x=4, dim_z=2)  # state: x, y, vx, vy
        self.kf.x = np.array([[(e.lo + e.hi) / 2], [(e.y_lo + e.y_hi) / 2], [0.0], [0.0]])
        self.kf.H = np.hstack([np.eye(2), np.zeros((2, 2))])
        self.kf.P = np.diag([config.measurement_sigma_along_m ** 2,
                             config.measurement_sigma_across_m ** 2,
                             (config.max_speed_mps / 2) ** 2,
                             config.lateral_speed_sigma_mps ** 2])
        self.R = np.diag([config.measurement_sigma_along_m ** 2,
                          config.measurement_sigma_across_m ** 2])
        self.length_m, self.width_m = e.length, min(e.width, config.max_width_m)
        self.z_min_m, self.z_max_m = detection.box.z_min_m, detection.box.z_max_m
        self.age = self.missed = self.missed_in_view = self.complete_hits = 0
        self.speed_sigma_at_hit, self.travel_rad = math.inf, 0.0
        self.confirmed = config.min_hits <= 1
        self.time_ns = _measured_ns(detection)
        self.offset_ns = self.time_ns - detection.stamp_ns
        self.hits = [_Hit(detection, self.time_ns, e, BOTH, hidden)]
        self._placed: tuple[tuple[float, float], tuple[_Hit, ...], FloatArray] | None = None

    @property
    def position(self) -> FloatArray:
        return np.asarray(self.kf.x[:2, 0], dtype=np.float64)

    @property
    def velocity(self) -> FloatArray:
        return np.asarray(self.kf.x[2:, 0], dtype=np.float64)

    def placed_centres(self) -> FloatArray:
        """The centre of the full box at each hit (:func:`_centres`), placed again only when
        the hits or the size changed: every ending track asks it of every host, each frame."""
        size, placed = (self.length_m, self.width_m), self._placed
        if not (placed and placed[0] == size and len(placed[1]) == len(self.hits)
                and all(a is b for a, b in zip(placed[1], self.hits, strict=True))):
            # the hits are held, so none of them is freed and its id reused
            placed = self._placed = (size, tuple(self.hits), _centres(self)[1])
        return placed[2]

    def box_extent(self) -> _Extent:
        """The predicted full box."""
        x, y = float(self.kf.x[0, 0]), float(self.kf.x[1, 0])  # floats: called per pair
        return _Extent(x - self.length_m / 2, x + self.length_m / 2,
                       y - self.width_m / 2, y + self.width_m / 2)

    def predict_to(self, time_ns: int) -> None:
        """Constant velocity to ``time_ns``, white-noise acceleration along and across."""
        dt = (time_ns - self.time_ns) * 1e-9
        if dt == 0:
            return
        F = np.eye(4)
        F[0, 2] = F[1, 3] = dt
        config = self.config
        along, across = config.accel_sigma_along_mps2 ** 2, config.accel_sigma_across_mps2 ** 2
        Q = np.zeros((4, 4))
        for k, g in ((0, along), (1, across)):  # Q = [[dt^4/4, dt^3/2], [dt^3/2, dt^2]] x G
            Q[k, k], Q[k + 2, k + 2] = dt ** 4 / 4 * g, dt ** 2 * g
            Q[k, k + 2] = Q[k + 2, k] = dt ** 3 / 2 * g
        self.kf.predict(F=F, Q=Q)
        self.time_ns = time_ns

    def anchor(self, extent: _Extent, hidden: tuple[bool, bool]) -> tuple[int, float]:
        """Which end measures this detection, and its innovation along x [m]."""
        config, box = self.config, self.box_extent()
        errors = {LOW: extent.lo - box.lo, HIGH: extent.hi - box.hi}
        if abs(extent.length - self.length_m) <= config.complete_tolerance_m:
            return BOTH, (errors[LOW] + errors[HIGH]) / 2
        seen = [edge for edge, h in zip((LOW, HIGH), hidden, strict=True) if not h]
        if len(self.hits) < config.min_hits:
            # No trusted prediction yet: the end in no shadow, the nearer if both are.
            sensor = config.sensor_xy_m[0]
            if len(seen) == 2 and not extent.lo < sensor < extent.hi:
                seen = [LOW if abs(extent.lo - sensor) < abs(extent.hi - sensor) else HIGH]
            if len(seen) == 1:
                return seen[0], errors[seen[0]]
        else:
            # The end in no shadow that agrees with the prediction.
            seen = [edge for edge in seen if abs(errors[edge]) <= config.edge_tolerance_m]
            if seen:
                edge = min(seen, key=lambda e: abs(errors[e]))
                return edge, errors[edge]
        edge = min((LOW, HIGH), key=lambda e: abs(errors[e]))
        return edge, errors[edge]

    def match(self, extent: _Extent, hidden: tuple[bool, bool]) -> _Match | None:
        """Gate and cost a group of detections (their extent, and which of its ends border
        a nearer object's shadow) against the prediction; None outside."""
        config, box = self.config, self.box_extent()
        along, across = _outer_gates(config)
        if (extent.gap(box) > along or extent.y_lo - box.y_hi > across
                or box.y_lo - extent.y_hi > across):
            return None
        anchor, along_error = self.anchor(extent, hidden)
        P, R = self.kf.P, self.R
        sigma_along, sigma_across = (math.sqrt(P[0, 0] + R[0, 0]), math.sqrt(P[1, 1] + R[1, 1]))
        gate_along = min(config.gate_along_m + config.gate_sigmas * sigma_along,
                         max(config.max_gate_along_m, config.gate_along_m))
        gate_across = min(config.gate_across_m + config.gate_sigmas * sigma_across,
                          max(config.max_gate_across_m, config.gate_across_m))
        margin, tolerance = config.inside_margin_m, config.edge_tolerance_m
        sensor_y = config.sensor_xy_m[1]
        across_error = extent.near(sensor_y)[0] - box.near(sensor_y)[0]
        # A piece inside the predicted box whose edge is off is a middle piece (neither end
        # seen) or a roof seen over a nearer vehicle (near side not seen): it keeps the
        # track alive and measures only the edges that agree.
        inside_x = extent.lo >= box.lo - margin and extent.hi <= box.hi + margin
        inside_y = extent.y_lo >= box.y_lo - margin and extent.y_hi <= box.y_hi + margin
        measure_x = not (inside_x and abs(along_error) > tolerance)
        measure_y = not (inside_x and inside_y and abs(across_error) > tolerance)
        cost = ((along_error / gate_along) ** 2 if measure_x else 0.0) + (
            (across_error / gate_across) ** 2 if measure_y else 0.0)
        return _Match(cost, anchor, measure_x, measure_y, hidden) if cost <= 1.0 else None

    def correct(self, detections: Sequence[Detection], match: _Match) -> None:
        """Update with the frame's pieces of this vehicle."""
        config, anchor = self.config, match.anchor
        detection = join_detections(detections)
        measured_ns = _measured_ns(detection)
        self.predict_to(measured_ns)
        extent = _deskewed(detection, float(self.velocity[0]))
        # The near side is the lateral anchor: the far side shows as more comes into view.
        sensor_y = config.sensor_xy_m[1]
        width = max(self.width_m, min(extent.width, config.max_width_m))
        self.kf.x[1, 0] += extent.near(sensor_y)[1] * (width - self.width_m) / 2
        self.width_m = width
        rows, values = [], []
        if match.measure_x:
            # The full box grows at its far end: keep the anchor end where it is.
            length = max(self.length_m, extent.length)
            self.kf.x[0, 0] -= anchor * (length - self.length_m) / 2
            self.length_m = length
            rows.append(0)
            values.append({LOW: extent.lo + length / 2, HIGH: extent.hi - length / 2,
                           BOTH: (extent.lo + extent.hi) / 2}[anchor])
            self.complete_hits += anchor == BOTH
        if match.measure_y:
            rows.append(1)
            values.append(extent.y_centre(sensor_y, width))
        if rows:
            self.kf.update(np.array(values).reshape(-1, 1), R=self.R[np.ix_(rows, rows)],
                           H=self.kf.H[rows])
        # A vehicle's near side sliding into a nearer one's shadow looks like sideways
        # motion; no vehicle moves across the road faster than a lane change.
        limit = config.max_lateral_speed_mps
        self.kf.x[3, 0] = min(max(float(self.kf.x[3, 0]), -limit), limit)
        self.z_min_m = min(self.z_min_m, detection.box.z_min_m)
        self.z_max_m = max(self.z_max_m, detection.box.z_max_m)
        self.hits.append(_Hit(detection, measured_ns, extent, anchor, match.hidden,
                              match.measure_x, match.measure_y))
        self.offset_ns = measured_ns - detection.stamp_ns
        self.missed = self.missed_in_view = 0
        self.speed_sigma_at_hit = math.sqrt(self.kf.P[2, 2])
        self.confirmed = self.confirmed or len(self.hits) >= config.min_hits
        if abs(float(self.velocity[0])) >= config.heading_min_speed_mps:
            self.travel_rad = 0.0 if self.velocity[0] > 0 else math.pi

    def established(self) -> bool:
        """Whether its motion was known well enough at its last hit to coast for seconds."""
        return (len(self.hits) >= 2 * self.config.min_hits
                and self.speed_sigma_at_hit <= ESTABLISHED_SIGMA_MPS)

    def settled(self) -> bool:
        """Whether it has been seen whole often enough for its length to be known."""
        return self.complete_hits >= self.config.merge_frames

    def takes_pieces(self) -> bool:
        """Whether pieces beyond its box may join it: while it moves (more of a vehicle
        comes into view), or while its length is not known yet."""
        return (float(np.hypot(*self.velocity)) >= self.config.merge_min_speed_mps
                or not self.settled())

    def absorb(self, other: _Track, *, span: bool = True) -> None:
        """Take over ``other``, a piece of the same vehicle that was tracked apart: the box
        spans both (``span``: nose to tail), or keeps its place at the longer length (one
        on top of the other)."""
        mine, theirs = self.box_extent(), other.box_extent()
        if span:
            lo, hi = min(mine.lo, theirs.lo), max(mine.hi, theirs.hi)
            self.kf.x[0, 0], self.length_m = (lo + hi) / 2, hi - lo
        else:
            self.length_m = max(self.length_m, other.length_m)
        self.width_m = max(self.width_m, other.width_m)
        self.z_min_m = min(self.z_min_m, other.z_min_m)
        self.z_max_m = max(self.z_max_m, other.z_max_m)
        by_stamp: dict[int, list[_Hit]] = {}
        for hit in self.hits + other.hits:
            by_stamp.setdefault(hit.detection.stamp_ns, []).append(hit)
        self.hits = []
        for stamp in sorted(by_stamp):
            group = by_stamp[stamp]
            if len(group) > 1:
                detection = join_detections([h.detection for h in group])
                hidden = (min(group, key=lambda h: h.extent.lo).hidden[0],
                          max(group, key=lambda h: h.extent.hi).hidden[1])
                group = [_Hit(detection, _measured_ns(detection), _extent([detection]), BOTH,
                              hidden, any(h.measured_x for h in group),
                              any(h.measured_y for h in group))]
            self.hits.append(group[0])
        self.age = max(self.age, other.age)
        self.confirmed = self.confirmed or other.confirmed

    def continued_by(self, other: _Track) -> bool:
        """Whether ``other``, a young confirmed track, is this lost track's vehicle come
        back: in its lane, inside its predicted box grown for the time unseen (capped at
        ``max_gate_along_m``), at its speed. Only a track whose speed was known waits."""
        config, box, seen = self.config, self.box_extent(), other.hits[-1].extent
        if (not (self.speed_sigma_at_hit <= ESTABLISHED_SIGMA_MPS and other.confirmed)
                or other.hits[0].measured_ns <= self.hits[-1].measured_ns):
            return False
        unseen_s = (other.hits[-1].measured_ns - self.hits[-1].measured_ns) * 1e-9
        grow = min(config.edge_tolerance_m
                   + config.gate_sigmas * self.speed_sigma_at_hit * unseen_s
                   + config.reid_accel_mps2 * unseen_s ** 2 / 2, config.max_gate_along_m)
        speed_tolerance = (config.merge_speed_tolerance_mps
                           + config.gate_sigmas * math.sqrt(other.kf.P[2, 2]))
        return (seen.same_lane(box, config.sensor_xy_m[1], config.merge_across_m)
                and seen.lo >= box.lo - grow and seen.hi <= box.hi + grow
                and abs(float(other.velocity[0] - self.velocity[0])) <= speed_tolerance)

    def revive(self, other: _Track) -> None:
        """Continue with ``other`` (see :meth:`continued_by`): its filter, after our hits.

        Its box is the part seen so far; the full box keeps the end of it that agrees
        with our prediction, and the near side.
        """
        box, seen = self.box_extent(), other.hits[-1].extent
        anchor = LOW if abs(seen.lo - box.lo) <= abs(seen.hi - box.hi) else HIGH
        length, width = max(self.length_m, other.length_m), max(self.width_m, other.width_m)
        self.kf = other.kf
        self.kf.x[0, 0] -= anchor * (length - other.length_m) / 2
        self.kf.x[1, 0] += seen.near(self.config.sensor_xy_m[1])[1] * (width - other.width_m) / 2
        self.length_m, self.width_m = length, width
        self.time_ns, self.offset_ns = other.time_ns, other.offset_ns
        self.z_min_m = min(self.z_min_m, other.z_min_m)
        self.z_max_m = max(self.z_max_m, other.z_max_m)
        self.hits = self.hits + other.hits
        self.missed, self.missed_in_view = other.missed, other.missed_in_view
        self.complete_hits += other.complete_hits
        self.speed_sigma_at_hit = other.speed_sigma_at_hit
        self.travel_rad = other.travel_rad
        self.confirmed = True

    def snapshot(self, stamp_ns: int, state: TrackState | None = None) -> TrackSnapshot:
        if state is None:
            state = (TrackState.TENTATIVE if not self.confirmed
                     else TrackState.LOST if self.missed else TrackState.CONFIRMED)
        x, y = (float(v) for v in self.position)
        box = OrientedBox(x, y, self.length_m, self.width_m, self.travel_rad,
                          self.z_min_m, self.z_max_m)
        vx, vy = (float(v) for v in self.velocity)
        return TrackSnapshot(self.track_id, state, stamp_ns, box, (vx, vy), self.age,
                             len(self.hits), self.missed)


# --- a finished track -------------------------------------------------------------------------

def _line_at(times_s: FloatArray, values: FloatArray, at_s: float) -> FloatArray:
    """Least-squares line through (times, values), per column, evaluated at ``at_s``."""
    if times_s.size < 2:
        return np.asarray(values[0], dtype=np.float64)
    _slope, intercept = np.polyfit(times_s - at_s, values, 1)
    return np.asarray(intercept, dtype=np.float64)


def _pass_time(times_s: FloatArray, xs: FloatArray, vx: float, direction: int,
               ) -> tuple[float, bool]:
    """When x first crossed 0 in the direction of travel; whether that was extrapolated."""
    ahead = direction * xs >= 0
    crossed = np.flatnonzero(ahead[1:] & ~ahead[:-1])
    if crossed.size:
        i = int(crossed[0])
        x0, x1, t0, t1 = xs[i], xs[i + 1], times_s[i], times_s[i + 1]
        return float(t0 - x0 * (t1 - t0) / (x1 - x0)), False
    nearest = int(np.argmin(np.abs(xs)))
    if abs(vx) < 0.1:
        return float(times_s[nearest]), True
    return float(times_s[nearest] - xs[nearest] / vx), True


class _KnownPositions:
    """A coordinate known at some times (the centre in frames that showed the whole
    vehicle, or in frames that measured an end): linear between them, and beyond them the
    line through the nearest ``fit_frames``."""

    def __init__(self, times_s: FloatArray, x_m: FloatArray, fit_frames: int) -> None:
        self.times_s, self.x_m, self.fit_frames = times_s, x_m, fit_frames

    @property
    def known(self) -> bool:
        return self.times_s.size >= 2 and float(np.ptp(self.times_s)) > 0

    def at(self, t_s: float) -> float:
        return float(self.at_times(np.array([t_s]))[0])

    def at_times(self, t_s: FloatArray) -> FloatArray:
        """(M,) the coordinate at each of ``t_s`` (one line fit per side, not per time)."""
        t, x, k = self.times_s, self.x_m, self.fit_frames
        out = np.interp(t_s, t, x)
        for outside, near in ((t_s < t[0], slice(0, k)), (t_s > t[-1], slice(-k, None))):
            if not outside.any():
                continue
            if np.ptp(t[near]) <= 0:
                out[outside] = x[near][0]
            else:
                slope, intercept = np.polyfit(t[near], x[near], 1)
                out[outside] = slope * t_s[outside] + intercept
        return out


def _centres(track: _Track) -> tuple[FloatArray, FloatArray, npt.NDArray[np.bool_]]:
    """Times since the first hit [s], the full box's centre at each hit [m], placed from
    the end of each detection that its whole-vehicle frames say it showed, and which of
    them measure the vehicle's motion: an end seen (not the edge of a nearer vehicle's
    shadow, which moves at its own speed), where three or more hits have one."""
    config, hits, length = track.config, track.hits, track.length_m
    t0 = hits[0].measured_ns
    times = np.array([(h.measured_ns - t0) * 1e-9 for h in hits])
    centres = np.empty((len(hits), 2))
    sensor_x, sensor_y = config.sensor_xy_m
    complete = np.array([abs(h.extent.length - length) <= config.complete_tolerance_m
                         for h in hits])
    # Frames that showed the whole vehicle place it exactly; they are the reference for
    # which end every other frame showed (the live choice had only the frames before).
    reference = _KnownPositions(times[complete], np.array(
        [(h.extent.lo + h.extent.hi) / 2 for h in hits])[complete], config.end_fit_frames)
    reference_x = reference.at_times(times) if reference.known else None
    real_end = np.zeros(len(hits), dtype=bool)

    def place(i: int, x: float | None) -> None:
        # Frame i's centre from its anchor end, now that the whole length is known: the end
        # whose placing lies nearest ``x`` (where the vehicle is known to be) if given.
        hit = hits[i]
        e, anchor = hit.extent, hit.anchor
        ends = {LOW: e.lo + length / 2, HIGH: e.hi - length / 2}
        if complete[i]:
            anchor = BOTH
        elif x is not None:
            anchor = min((LOW, HIGH), key=lambda edge: abs(ends[edge] - x))
        elif anchor == BOTH:  # whole against a length that has grown since
            seen = [edge for edge, h in zip((LOW, HIGH), hit.hidden, strict=True) if not h]
            near = LOW if abs(e.lo - sensor_x) < abs(e.hi - sensor_x) else HIGH
            anchor = seen[0] if len(seen) == 1 else near
        centres[i] = ({**ends, BOTH: (e.lo + e.hi) / 2}[anchor],
                      e.y_centre(sensor_y, track.width_m))
        real_end[i] = anchor == BOTH or not hit.hidden[0 if anchor == LOW else 1]

    if reference_x is None:
        for i in range(len(hits)):
            place(i, None)
    elif not config.carry_centres:
        for i in range(len(hits)):
            place(i, float(reference_x[i]))
    else:
        # Between whole-vehicle frames, where they say; beyond them, frame by frame from the
        # centres placed last: a line through the whole frames' ends, carried on for
        # seconds, missed a truck pulling away from a stop at 1.5 m/s^2 by metres, and took
        # the front end that the view's edge cut for the front.
        inside = np.flatnonzero(complete)
        first, last = int(inside[0]), int(inside[-1])
        for i in range(first, last + 1):
            place(i, float(reference_x[i]))
        k = config.end_fit_frames
        ahead = list(range(max(first, last - k + 1), last + 1))  # the nearest last
        behind = list(range(min(last, first + k - 1), first - 1, -1))
        for placed, run in ((ahead, range(last + 1, len(hits))),
                            (behind, range(first - 1, -1, -1))):
            for i in run:
                near, far = placed[-1], placed[-min(k, len(placed))]
                dt = times[near] - times[far]
                speed = (centres[near, 0] - centres[far, 0]) / dt if dt else 0.0
                place(i, float(centres[near, 0] + speed * (times[i] - times[near])))
                placed.append(i)
    # Pieces that measured no end (or no near side) take the centre between their
    # neighbours' and stay out of the fits.
    for axis, measured in enumerate((np.array([h.measured_x for h in hits]),
                                     np.array([h.measured_y for h in hits]))):
        if measured.any() and not measured.all():
            known = _KnownPositions(times[measured], centres[measured, axis],
                                    config.end_fit_frames)
            centres[~measured, axis] = (
                known.at_times(times[~measured]) if known.known
                else centres[measured, axis][0])
    motion = np.array([h.measured_x for h in hits])
    if (motion & real_end).sum() >= 3:
        motion &= real_end
    return times, centres, motion


def _finish(track: _Track, reason: FinishReason) -> VehicleTrack:
    """Summarise a confirmed track as one vehicle (see :class:`VehicleTrack`)."""
    config, hits, length = track.config, track.hits, track.length_m
    t0 = hits[0].measured_ns
    times, centres, fit = _centres(track)
    fit = fit if fit.sum() >= 2 else np.ones(len(hits), dtype=bool)
    if fit.sum() >= 2:
        fit_times, fit_centres = times[fit], centres[fit]
        k = min(config.end_fit_frames, len(fit_times))
        start = _line_at(fit_times[:k], fit_centres[:k], float(fit_times[0]))
        end = _line_at(fit_times[-k:], fit_centres[-k:], float(fit_times[-1]))
        velocity = (end - start) / (fit_times[-1] - fit_times[0])
    else:
        velocity = track.velocity
    vx, vy = float(velocity[0]), float(velocity[1])
    direction = -1 if vx < 0 else 1
    pass_s, extrapolated = _pass_time(times, centres[:, 0], vx, direction)
    return VehicleTrack(
        track_id=track.track_id, detections=tuple(h.detection for h in hits),
        measured_ns=np.array([h.measured_ns for h in hits], dtype=np.int64),
        centres_m=centres, measures_motion=fit, velocity_mps=(vx, vy),
        pass_time_ns=t0 + round(pass_s * 1e9),
        pass_time_extrapolated=extrapolated, direction=direction,
        lateral_offset_m=float(np.mean(centres[:, 1])), length_m=length,
        width_m=track.width_m, height_m=track.z_max_m, age_frames=track.age,
        finish_reason=reason)


# --- the tracker ------------------------------------------------------------------------------

@dataclass(frozen=True)
class _Together:
    """Two tracks seen moving nose to tail: frames so far, and the range of their gap [m]."""

    frames: int
    gap_min: float
    gap_max: float


Groups = list[list[int]]
Matches = dict[int, tuple[list[int], _Match]]


class Tracker:
    """SORT over the frames of one sensor: :meth:`update` per frame in time order, then
    :meth:`finish_all` at the end of the stream."""

    def __init__(self, config: TrackerConfig | None = None) -> None:
        """Start with no tracks; ids count up from 1."""
        self.config = config or TrackerConfig()
        self._tracks: list[_Track] = []
        self._next_id = 1
        self._last_stamp_ns: int | None = None
        self._together: dict[tuple[int, int], _Together] = {}
        self._lost: list[_Track] = []
        self.fragments_dropped = 0
        self._recent: list[VehicleTrack] = []
        self._held: list[VehicleTrack] = []
        self._group_views: dict[tuple[int, ...], tuple[_Extent, tuple[bool, bool]]] = {}

    def update(self, stamp_ns: int, detections: Sequence[Detection]) -> TrackerOutput:
        """Track one frame's detections (road frame), all stamped ``stamp_ns``.

        Raises:
            CoreError: If ``stamp_ns`` is not after the previous frame's (a repeated or
                out-of-order frame; the caller drops it or starts a new tracker), or a
                detection carries another stamp.

        """
        stamp_ns = self._check_frame(stamp_ns, detections)
        dets = [d for d in detections if self._in_roi(d.box.center)]
        # 1. Predict every live track to this frame.
        for track in self._tracks + self._lost:
            track.predict_to(stamp_ns + track.offset_ns)
        # 2. Cut detections that span several confirmed tracks (a queue joined as one).
        confirmed = [t.box_extent() for t in self._tracks if t.confirmed]
        dets = [piece for det in dets for piece in self._split_by_tracks(det, confirmed)]
        self._group_views = {}
        shadows = _Shadows(dets, self.config.sensor_xy_m)
        # 3. Join the pieces that lie inside one track's predicted box (cab and trailer).
        groups = self._group_inside(dets)
        # 4. Gate and assign groups (Hungarian), confirmed tracks before tentative ones.
        matches: Matches = {}
        for confirmed in (True, False):
            tier = [i for i, t in enumerate(self._tracks) if t.confirmed == confirmed]
            self._assign(tier, dets, shadows, groups, matches)
        # 5. Join the groups left over that continue a matched track nose to tail.
        leftovers = self._attach(dets, shadows, groups, matches)
        # 6. Correct each matched track with its pieces.
        for i, (group, match) in matches.items():
            self._tracks[i].correct([dets[j] for j in group], match)
        matched = {self._tracks[i].track_id for i in matches}
        # 7. Start a tentative track for the rest, neighbours nose to tail as one.
        for group in self._births(dets, shadows, leftovers):
            detection = join_detections([dets[j] for j in group])
            hidden = shadows.hidden_edges(_extent([detection]), group)
            self._tracks.append(_Track(self._next_id, detection, hidden, self.config))
            matched.add(self._next_id)
            self._next_id += 1
        # 8. Merge tracks that keep moving rigidly nose to tail (one truck tracked apart).
        self._merge_together(matched)
        # 9. Hand young tracks that continue a lost one back to it.
        self._reidentify()
        # 10. Age: count misses, drop stale tentative tracks, finish lost or departed ones.
        return self._age(stamp_ns, matched, shadows)

    def finish_all(self) -> tuple[VehicleTrack, ...]:
        """End of stream: every live confirmed track as a vehicle; tentative ones dropped.

        The tracker is empty afterwards (and still expects later stamps).
        """
        reasons = {id(t): FinishReason.LOST for t in self._lost}
        ending = sorted((t for t in self._lost + self._tracks if t.confirmed),
                        key=lambda t: len(t.hits))
        finished = []
        for track in ending:  # shortest first: a piece joins a longer track still here
            self._tracks = [t for t in self._tracks if t is not track]
            self._lost = [t for t in self._lost if t is not track]
            if not self._merged_as_piece(track):
                finished.append(_finish(track, reasons.get(id(track),
                                                           FinishReason.END_OF_STREAM)))
        self._tracks, self._lost, self._together = [], [], {}
        return tuple(self._vehicles(sorted(finished, key=lambda v: v.track_id), final=True))

    def _vehicles(self, finished: list[VehicleTrack], *, final: bool = False,
                  ) -> list[VehicleTrack]:
        """The finished tracks that are vehicles, and the held ones now released.

        A short one that never crossed x = 0 while seen is counted in ``fragments_dropped``
        instead; a longer one is held until its pass is past (``final``: the stream ended),
        then dropped the same way if another track saw that pass (``duplicate_pass_s``).
        """
        config = self.config
        vehicles = [v for v in finished if not v.pass_time_extrapolated
                    or v.hits >= config.min_hits_without_pass]
        self.fragments_dropped += len(finished) - len(vehicles)
        # Kept a while: a piece of one of them may end later.
        if self._last_stamp_ns is not None:
            keep_ns = self._last_stamp_ns - round(
                max(2 * config.reid_window_s, 2 * config.duplicate_pass_s) * 1e9)
            self._recent = [v for v in self._recent if v.t_last_ns >= keep_ns] + vehicles
        self._held += [v for v in vehicles if v.pass_time_extrapolated]
        released, held = [], []
        now_ns = self._last_stamp_ns or 0
        for vehicle in self._held:
            if self._seen_passing(vehicle):
                self.fragments_dropped += 1
            elif final or now_ns > vehicle.pass_time_ns + round(config.duplicate_pass_s * 1e9):
                released.append(vehicle)
            else:
                held.append(vehicle)
        self._held = held
        return [v for v in vehicles if not v.pass_time_extrapolated] + released

    def _seen_passing(self, vehicle: VehicleTrack) -> bool:
        """Whether another track saw a pass like ``vehicle``'s extrapolated one: a finished
        vehicle that crossed x = 0 while seen, or a live confirmed track past x = 0 (its
        crossing time from its filtered position and speed). In the frames where both were
        seen, ``vehicle`` must lie inside the other's full box (grown by
        ``edge_tolerance_m``): a piece of it, not the vehicle tailgating it."""
        config = self.config
        speed = vehicle.speed_at_pass_mps()

        def like_its_pass(t_ns: int, lateral: float, v: float, direction: int) -> bool:
            return (direction == vehicle.direction
                    and abs(t_ns - vehicle.pass_time_ns) <= config.duplicate_pass_s * 1e9
                    and abs(lateral - vehicle.lateral_offset_m) <= config.duplicate_across_m
                    and abs(v - speed) <= config.duplicate_speed_mps)

        # Candidates by their pass first (cheap); centres placed only for those that match.
        candidates: list[tuple[list[int], Callable[[], FloatArray], float]] = [
            ([d.stamp_ns for d in v.detections], lambda v=v: v.centres_m[:, 0], v.length_m)
            for v in self._recent if v is not vehicle and not v.pass_time_extrapolated
            and like_its_pass(v.pass_time_ns, v.lateral_offset_m, v.speed_at_pass_mps(),
                              v.direction)]
        for track in self._tracks + self._lost:
            x, vx = float(track.kf.x[0, 0]), float(track.kf.x[2, 0])
            if (track.confirmed and vx != 0 and x * vx > 0
                    and like_its_pass(track.time_ns - round(x / vx * 1e9),
                                      float(track.kf.x[1, 0]), abs(vx), 1 if vx > 0 else -1)):
                candidates.append(([h.detection.stamp_ns for h in track.hits],
                                   lambda t=track: t.placed_centres()[:, 0], track.length_m))
        if not candidates:
            return False
        seen = {d.stamp_ns: _extent([d]) for d in vehicle.detections}
        reach = config.edge_tolerance_m
        return any(
            all(x - length / 2 - reach <= seen[k].lo and seen[k].hi <= x + length / 2 + reach
                for k, x in zip(stamps, centres().tolist(), strict=True) if k in seen)
            for stamps, centres, length in candidates)

    # the steps
    def _check_frame(self, stamp_ns: int, detections: Sequence[Detection]) -> int:
        stamp_ns = int(stamp_ns)
        if self._last_stamp_ns is not None and stamp_ns <= self._last_stamp_ns:
            msg = (f'Frame stamp {stamp_ns!r} ns is not after the previous frame\'s '
                   f'{self._last_stamp_ns!r} ns: stamps must increase (repeated or '
                   f'out-of-order frame)')
            raise CoreError(msg)
        wrong = [d.stamp_ns for d in detections if d.stamp_ns != stamp_ns]
        if wrong:
            msg = f'Detections of frame {stamp_ns!r} ns carry other stamps: {wrong[:3]!r}'
            raise CoreError(msg)
        self._last_stamp_ns = stamp_ns
        return stamp_ns

    def _in_roi(self, xy: FloatArray) -> bool:
        (x_lo, x_hi), (y_lo, y_hi) = self.config.roi_x_m, self.config.roi_y_m
        return bool(x_lo <= xy[0] <= x_hi and y_lo <= xy[1] <= y_hi)

    def _split_by_tracks(self, det: Detection, boxes: Sequence[_Extent]) -> list[Detection]:
        """``det`` cut between the predicted ``boxes`` of the confirmed tracks that it
        covers at least half of (nose to tail in one lane, or side by side in two: at range
        the clustering joins a far lane's roofs to the near lane's vehicles), each point to
        the nearest box; itself if it covers fewer than two apart."""
        e = _extent([det])

        def overlap(lo: float, hi: float, box_lo: float, box_hi: float) -> float:
            return min(hi, box_hi) - max(lo, box_lo)

        covered = [box for box in boxes
                   if overlap(e.lo, e.hi, box.lo, box.hi) >= box.length / 2
                   and overlap(e.y_lo, e.y_hi, box.y_lo, box.y_hi) >= box.width / 2]
        if len(covered) < 2 or any(
                a.gap(b) < 0 and overlap(a.y_lo, a.y_hi, b.y_lo, b.y_hi) > 0
                for n, a in enumerate(covered) for b in covered[n + 1:]):
            return [det]  # one vehicle, or tracks that overlap: nothing to cut between
        x, y = (det.points[k].astype(np.float64) for k in ('x', 'y'))
        distance = np.stack([
            np.hypot(np.maximum.reduce([box.lo - x, x - box.hi, np.zeros_like(x)]),
                     np.maximum.reduce([box.y_lo - y, y - box.y_hi, np.zeros_like(y)]))
            for box in covered])
        piece_of = np.argmin(distance, axis=0)
        pieces = [det.points[piece_of == k] for k in range(len(covered))]
        return [Detection(det.stamp_ns, _points_box(p), p) for p in pieces if len(p)]

    def _group_inside(self, dets: Sequence[Detection]) -> Groups:
        """Groups of detections: those mostly inside exactly one track's box together."""
        config, sensor_y = self.config, self.config.sensor_xy_m[1]
        owned: dict[int, list[int]] = {}
        singles: Groups = []
        boxes = [track.box_extent() for track in self._tracks]
        box_lo = np.array([box.lo for box in boxes]) - config.inside_margin_m
        box_hi = np.array([box.hi for box in boxes]) + config.inside_margin_m
        for j, det in enumerate(dets):
            e = _extent([det])
            overlap = np.minimum(e.hi, box_hi) - np.maximum(e.lo, box_lo)
            owners = [i for i in np.flatnonzero(overlap >= e.length / 2).tolist()
                      if e.same_lane(boxes[i], sensor_y, config.merge_across_m)]
            if len(owners) == 1:
                owned.setdefault(owners[0], []).append(j)
            else:
                singles.append([j])
        return list(owned.values()) + singles

    def _match(self, track: _Track, dets: Sequence[Detection], shadows: _Shadows,
               group: list[int]) -> _Match | None:
        key = tuple(group)
        if key not in self._group_views:  # the extent and shadows of a group, once a frame
            extent = _extent([dets[j] for j in group])
            self._group_views[key] = (extent, shadows.hidden_edges(extent, group))
        return track.match(*self._group_views[key])

    def _assign(self, tier: list[int], dets: Sequence[Detection], shadows: _Shadows,
                groups: Groups, matches: Matches) -> None:
        """Hungarian assignment of the groups still free to the tracks of one tier."""
        taken = {j for group, _ in matches.values() for j in group}
        free = [g for g in groups if not taken.intersection(g)]
        if not tier or not free:
            return
        pairs: dict[tuple[int, int], _Match] = {}
        cost = np.full((len(tier), len(free)), 1e9)
        # The outer gates of every pair at once, as arrays; the full gate only where they pass.
        boxes = np.array([_as_row(self._tracks[i].box_extent()) for i in tier])
        extents = np.array([_as_row(_extent([dets[j] for j in group])) for group in free])
        along, across = _outer_gates(self.config)
        gap = np.maximum(extents[None, :, 0] - boxes[:, None, 1],
                         boxes[:, None, 0] - extents[None, :, 1])
        near = ((gap <= along) & (extents[None, :, 2] - boxes[:, None, 3] <= across)
                & (boxes[:, None, 2] - extents[None, :, 3] <= across))
        for r, c in zip(*(index.tolist() for index in np.nonzero(near)), strict=True):
            match = self._match(self._tracks[tier[r]], dets, shadows, free[c])
            if match is not None:
                pairs[r, c], cost[r, c] = match, match.cost
        for r, c in zip(*linear_sum_assignment(cost), strict=True):
            if (r, c) in pairs:
                matches[tier[r]] = (list(free[c]), pairs[r, c])

    def _attach(self, dets: Sequence[Detection], shadows: _Shadows, groups: Groups,
                matches: Matches) -> Groups:
        """Join free groups that continue a matched track; return the groups still free."""
        taken = {j for group, _ in matches.values() for j in group}
        free = [g for g in groups if not taken.intersection(g)]
        unmatched = [t for i, t in enumerate(self._tracks) if i not in matches]
        wanted = [g for g in free
                  if any(self._match(t, dets, shadows, g) is not None for t in unmatched)]
        grown: set[int] = set()
        changed = True
        while changed:  # a piece joined may bring the next one within reach
            changed = False
            for group in [g for g in free if g not in wanted]:
                target = self._continued(dets, shadows, group, matches)
                if target is not None:
                    matches[target][0].extend(group)
                    grown.add(target)
                    free.remove(group)
                    changed = True
        for i in grown:  # the anchor of a grown group may have changed
            group = matches[i][0]
            matches[i] = (group, self._match(self._tracks[i], dets, shadows, group)
                          or matches[i][1])
        return free

    def _continued(self, dets: Sequence[Detection], shadows: _Shadows, group: list[int],
                   matches: Matches) -> int | None:
        """The matched track that ``group`` continues nose to tail in its lane, if any."""
        best: tuple[float, int] | None = None
        e = _extent([dets[j] for j in group])
        for i, (members, _) in matches.items():
            track = self._tracks[i]
            if not track.takes_pieces():
                continue
            box, mine = track.box_extent(), _extent([dets[j] for j in members])
            joined = _Extent(min(box.lo, mine.lo), max(box.hi, mine.hi), box.y_lo, box.y_hi)
            gap = e.gap(joined)
            if (e.same_lane(box, self.config.sensor_xy_m[1], self.config.merge_across_m)
                    and gap <= self._gap_limit(e, joined, shadows, group,
                                               self.config.merge_gap_m)
                    and (best is None or gap < best[0])):
                best = (gap, i)
        return None if best is None else best[1]

    def _gap_limit(self, piece: _Extent, other: _Extent, shadows: _Shadows,
                   group: list[int], seen_gap_m: float) -> float:
        """How far nose to tail ``piece`` may be from ``other`` to be part of it: up to
        ``seen_gap_m`` if the gap is seen, ``merge_hidden_gap_m`` if it lies in a shadow."""
        low, high = shadows.hidden_edges(piece, group)
        facing_hidden = high if piece.hi <= other.lo else low
        return self.config.merge_hidden_gap_m if facing_hidden else seen_gap_m

    def _births(self, dets: Sequence[Detection], shadows: _Shadows, free: Groups) -> Groups:
        """Free groups, one per new track: neighbours nose to tail in one lane joined if
        they touch or the gap between them is hidden. A gap seen between two new objects
        may be a queue's: they are joined later if they move together."""
        config = self.config
        births: list[tuple[list[int], _Extent]] = []
        # Nearest the sensor first: a farther piece may lie in a nearer one's shadow.
        for group in sorted(free, key=lambda g: min(abs(dets[j].box.center_x_m) for j in g)):
            e = _extent([dets[j] for j in group])
            for k, (birth, b) in enumerate(births):
                if (e.same_lane(b, config.sensor_xy_m[1], config.merge_across_m)
                        and e.gap(b) <= self._gap_limit(e, b, shadows, group,
                                                        config.inside_margin_m)):
                    births[k] = (birth + group, _extent([dets[j] for j in birth + group]))
                    break
            else:
                births.append((list(group), e))
        return [birth for birth, _ in births]

    def _merge_together(self, matched: set[int]) -> None:
        """Merge pairs of matched tracks that have moved rigidly nose to tail long enough,
        or that overlap by half the shorter one's length at one speed (within the
        tolerance and their uncertainty) for ``min_hits`` frames (two vehicles cannot:
        that is one vehicle seen in two pieces, say a roof over a nearer car and the rest,
        standing or not)."""
        config = self.config
        # A confirmed track coasting on top of a matched one is a duplicate, not a vehicle
        # hidden behind it: in one lane nothing hides behind a vehicle.
        tracks = [t for t in self._tracks if t.track_id in matched or t.confirmed]
        together: dict[tuple[int, int], _Together] = {}
        merged: set[int] = set()
        boxes = [t.box_extent() for t in tracks]
        lanes = _same_lane_pairs(boxes, config.sensor_xy_m[1], config.merge_across_m)
        for n, a in enumerate(tracks):
            for m in range(n + 1, len(tracks)):
                b = tracks[m]
                if not (a.track_id in matched or b.track_id in matched):
                    continue
                if merged:  # a track absorbed another and grew: its box from scratch
                    ea, eb = a.box_extent(), b.box_extent()
                    if not ea.same_lane(eb, config.sensor_xy_m[1], config.merge_across_m):
                        continue
                elif lanes[n, m]:
                    ea, eb = boxes[n], boxes[m]
                else:
                    continue
                gap = ea.gap(eb)
                speed_tolerance = config.merge_speed_tolerance_mps + config.gate_sigmas * (
                    math.sqrt(max(a.kf.P[2, 2], b.kf.P[2, 2])))
                overlapping = (-gap >= min(ea.length, eb.length) / 2
                               and abs(float(a.velocity[0] - b.velocity[0])) <= speed_tolerance)
                both = a.track_id in matched and b.track_id in matched
                if not overlapping and not (
                        both and gap <= config.merge_gap_m
                        and min(np.hypot(*a.velocity), np.hypot(*b.velocity))
                        >= config.merge_min_speed_mps
                        and np.hypot(*(a.velocity - b.velocity))
                        <= config.merge_speed_tolerance_mps):
                    continue
                key = (a.track_id, b.track_id)
                seen = self._together.get(key, _Together(0, gap, gap))
                now = _Together(seen.frames + 1, min(seen.gap_min, gap), max(seen.gap_max, gap))
                if not overlapping and now.gap_max - now.gap_min > config.merge_gap_change_m:
                    now = _Together(1, gap, gap)  # not rigid: start again
                together[key] = now
                needed = config.min_hits if overlapping else config.merge_frames
                if now.frames >= needed and not merged.intersection(key):
                    keep, drop = (a, b) if (b.track_id not in matched or (
                        both and len(a.hits) >= len(b.hits))) else (b, a)
                    keep.absorb(drop, span=not overlapping)
                    merged.add(drop.track_id)
        self._tracks = [t for t in self._tracks if t.track_id not in merged]
        self._together = {k: v for k, v in together.items() if not merged.intersection(k)}

    def _reidentify(self) -> None:
        """Young tracks that continue a lost one become it again (under its id)."""
        young = [t for t in self._tracks if len(t.hits) <= 3 * self.config.min_hits]
        for lost in sorted(self._lost, key=lambda t: -t.hits[-1].measured_ns):
            back = [t for t in young if lost.continued_by(t)]
            if not back:
                continue
            other = min(back, key=lambda t: t.hits[0].measured_ns)
            lost.revive(other)
            young.remove(other)
            self._tracks[self._tracks.index(other)] = lost
            self._lost.remove(lost)
            self._together = {k: v for k, v in self._together.items()
                              if other.track_id not in k}

    def _age(self, stamp_ns: int, matched: set[int], shadows: _Shadows) -> TrackerOutput:
        config = self.config
        live: list[_Track] = []
        lost: list[_Track] = []
        snapshots: list[TrackSnapshot] = []
        finished: list[VehicleTrack] = []
        for track in self._lost:
            track.age += 1
            track.missed += 1
            unseen_s = (stamp_ns + track.offset_ns - track.hits[-1].measured_ns) * 1e-9
            left = not self._in_roi(track.position)
            if (left or unseen_s > config.reid_window_s) and self._merged_as_piece(track):
                continue
            if left or unseen_s > config.reid_window_s:
                finished.append(_finish(track, FinishReason.LOST))
                snapshots.append(track.snapshot(stamp_ns, TrackState.FINISHED))
            else:
                lost.append(track)
                snapshots.append(track.snapshot(stamp_ns, TrackState.LOST))
        for track in self._tracks:
            track.age += 1
            if track.track_id not in matched:
                track.missed += 1
                hidden = track.established() and shadows.hides(track.box_extent())
                track.missed_in_view += not hidden
            left = not self._in_roi(track.position)
            if not track.confirmed:
                if not left and track.missed <= config.max_missed_tentative_frames:
                    live.append(track)
                    snapshots.append(track.snapshot(stamp_ns))
            elif (left or self._gone(track)) and self._merged_as_piece(track):
                continue
            elif left or (config.reid_window_s == 0 and self._gone(track)):
                finished.append(_finish(track, FinishReason.LEFT_ROI if left
                                        else FinishReason.LOST))
                snapshots.append(track.snapshot(stamp_ns, TrackState.FINISHED))
            elif self._gone(track):
                lost.append(track)
                snapshots.append(track.snapshot(stamp_ns, TrackState.LOST))
            else:
                live.append(track)
                snapshots.append(track.snapshot(stamp_ns))
        self._tracks, self._lost = live, lost
        return TrackerOutput(stamp_ns, tuple(snapshots), tuple(self._vehicles(finished)))

    def _merged_as_piece(self, track: _Track) -> bool:
        """Whether a confirmed track that ends was a piece of a vehicle tracked longer:
        inside that vehicle's full box (grown by ``edge_tolerance_m``), as its own frames
        place it, in ``piece_share`` of the piece's frames, and in its lane. Beside a busy
        road that is the part of a far-lane vehicle glimpsed between nearer ones, or a
        trailer tracked apart. The piece joins the vehicle if it is still tracked, else it
        is counted in ``fragments_dropped``."""
        config = self.config
        times = np.array([h.measured_ns for h in track.hits], dtype=np.int64)
        window_ns = round(config.reid_window_s * 1e9)
        hosts: list[_Track | VehicleTrack] = [
            t for t in self._tracks + self._lost
            if t is not track and t.confirmed and len(t.hits) >= len(track.hits)]
        hosts += [v for v in self._recent if v.hits >= len(track.hits)]
        for host in hosts:
            if isinstance(host, _Track):
                host_ns = np.array([h.measured_ns for h in host.hits], dtype=np.int64)
            else:
                host_ns = host.measured_ns
            if times[0] > host_ns[-1] + window_ns or times[-1] < host_ns[0] - window_ns:
                continue
            if isinstance(host, _Track):
                centres = host.placed_centres()
            else:
                centres = host.centres_m
            t_s = (host_ns - host_ns[0]) * 1e-9
            along = _KnownPositions(t_s, centres[:, 0], config.end_fit_frames)
            half_length = host.length_m / 2 + config.edge_tolerance_m
            at_s = (times - host_ns[0]) * 1e-9
            xs = along.at_times(at_s) if along.known else np.full(len(at_s), centres[0, 0])
            ys = np.interp(at_s, t_s, centres[:, 1])
            inside = 0
            for hit, x, y in zip(track.hits, xs.tolist(), ys.tolist(), strict=True):
                box = _Extent(x - host.length_m / 2, x + host.length_m / 2,
                              y - host.width_m / 2, y + host.width_m / 2)
                e = hit.extent
                inside += bool(e.same_lane(box, config.sensor_xy_m[1], config.merge_across_m)
                               and x - half_length <= e.lo and e.hi <= x + half_length)
            if inside >= config.piece_share * len(track.hits):
                if isinstance(host, _Track):
                    host.absorb(track, span=False)
                else:
                    self.fragments_dropped += 1
                return True
        return False

    def _gone(self, track: _Track) -> bool:
        """Whether a confirmed track has missed too many frames to stay live."""
        return (track.missed_in_view > self.config.max_missed_frames
                or track.missed > self.config.max_hidden_frames)
