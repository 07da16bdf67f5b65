"""One vehicle's frames registered into one dense model (step 5 of the method).

Input is what a finished track hands over (a ``VehicleObservation``): the vehicle's points in
every frame it was matched in, road frame, and the tracker's velocity. Output is the model in
the vehicle frame: x along the vehicle (front positive), y left, z up from the ground, origin
on the ground below the model's centre; with each frame's pose and the quality of every
registration, so downstream can tell a bad model.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from scipy import ndimage
from scipy.spatial import cKDTree

from ..io.frame import Frame
from .axles import AxleConfig, lower_envelope, wheel_valleys
from .checks import check_ranges, is_whole
from .errors import CoreError, ReconstructionError
from .objects import DENSE_FRAME_SHARE, spread_frames
from .registration import (
    RegistrationConfig,
    RegistrationResult,
    filterreg,
    ground_constrained_registration,
    voxel_downsample,
)

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class ReconstructionConfig:
    """How a pass becomes a model.

    Attributes:
        min_peak_share: Frames with fewer points than this share of the pass's densest frame
            are left out (the source paper's 20 %).
        min_frame_points: Frames with fewer points are left out whatever the share.
        outlier_neighbours: Statistical outlier removal: neighbours per point (the paper's 50).
        outlier_std_ratio: ... and the distance threshold in standard deviations (2).
        voxel_m: Voxel of the merged model [m] (the paper's 0.01 m).
        final_std_ratio: The merged model's outlier removal: its distance threshold in
            standard deviations (same neighbours). Length and width are measured on the
            merged points that pass ``outlier_std_ratio``.
        wheel_zone_m: Points below this height [m] that a frame's outlier test dropped are
            still merged (not registered) and face the final test: a wheel is a few sparse
            scan lines in one frame, which the 2 sigma test took (a dump truck kept 0.01 %
            of its points below 0.5 m, with them 0.9 %), and the axles are read from them.
        registration: Pairwise registration of two frames, coarse to fine. The fine voxel
            is 0.1 m, not the registration's own 0.05 m: on simulated passes it was as
            accurate and twice as fast (benchmarks/reconstruction.py).
        max_source_points: Points of the moving frame a registration uses at most (evenly
            strided): the E-step's cost grows with them. The station's dense frames want
            more (``config/station_reconstruction.yaml``): a side wall's end and the wheels
            are all that fix the slide along it, and 1000 of 10 000 points held too few.
        reverse_check_m: Each registration is also run the other way, and an edge whose two
            directions disagree by more than this along the road [m] is left out, as
            ambiguous (0: one way only, half the time). The station sets it
            (``config/station_reconstruction.yaml``): a closed box's rear half, seen before
            its rear face, registered 0.32 m off one way and 0.01 m the other.
        skip_edges: Each frame is also registered to the frames this many ahead (2, 3 ...):
            the pose graph then bridges a frame that registered badly.
        min_edge_fitness: A registration with a smaller inlier share is left out of the
            pose graph (the velocity prior holds that gap).
        prior_speed_sigma_mps: How far the vehicle's speed may stray from the tracker's
            mean between two frames [m/s]: the weight of the velocity prior. A flat trailer
            side does not fix the slide along the road; this does.
        prior_accel_sigma_mps2: How fast the vehicle's velocity may change [m/s^2]: the
            weight of the smooth-motion prior.
        prior_lateral_sigma_m: Sideways drift allowed between two frames [m].
        prior_height_sigma_m: Rise or fall allowed between two frames [m]: small, as the
            vehicle stays on the road, and the sparse top of a far vehicle fixes its height
            poorly.
        max_frames: At most this many frames, spread evenly over the pass: a vehicle
            crawling past shows the same side hundreds of times, and each adds
            registrations but no new surface.
        prior_yaw_sigma_deg: Turn allowed between two frames [deg], beyond the turn of the
            tracker's box centres where it handed them over (a path bending with the road),
            else beyond none.
        robust_scale: Edges whose error is many times this many standard deviations fade
            out (Cauchy weights), so a confidently wrong registration (one wheel matched to
            the next across a gap) cannot bend the whole pass.
        reskew_mps: A registered motion this close (median over the frames) to the one
            de-skewed with needs no second pass [m/s]. 0.2 smears a 0.1 s sweep by under 2
            cm, but costs more than that: a station truck at 4 m/s de-skewed with a speed 3 %
            (0.12 m/s) off came out 4.3 cm off in length (mean of six passes), 2.3 cm with
            the second pass, so the station sets 0.05. At the roadside 0.05 cost 25-95 %
            more time at the tracker's usual 1 %, and cost a full trailer's first axle
            spacing 0.2 m (``test_axles.py``), for 3-7 cm at the length p95.
        centre_sigma_m: How far a tracker's box centre strays from the vehicle's true
            position [m]; the centres are then smoothed with it under
            ``prior_accel_sigma_mps2`` before they become the motion priors (0: taken as
            they are). The station sets it (``config/station_reconstruction.yaml``): its
            trucks are longer than the sensors' view. At the roadside it made lengths worse
            (mean error 0.165 m against 0.141 m on the 63 vehicles of heavy_occlusion, seed
            0), so it is off.

    """

    min_peak_share: float = DENSE_FRAME_SHARE
    min_frame_points: int = 10
    outlier_neighbours: int = 50
    outlier_std_ratio: float = 2.0
    voxel_m: float = 0.01
    final_std_ratio: float = 4.0
    wheel_zone_m: float = 1.2
    registration: RegistrationConfig = field(
        default_factory=lambda: RegistrationConfig(fine_voxel_m=0.1))
    max_source_points: int = 1000
    reverse_check_m: float = 0.0
    skip_edges: tuple[int, ...] = ()
    min_edge_fitness: float = 0.3
    prior_speed_sigma_mps: float = 3.0
    prior_accel_sigma_mps2: float = 1.0
    prior_lateral_sigma_m: float = 0.05
    prior_height_sigma_m: float = 0.005
    max_frames: int = 30
    prior_yaw_sigma_deg: float = 0.2
    robust_scale: float = 3.0
    reskew_mps: float = 0.2
    centre_sigma_m: float = 0.0

    def __post_init__(self) -> None:
        """Check the values once."""
        checks = {
            'min_peak_share': 0 <= self.min_peak_share <= 1,
            'min_frame_points': is_whole(self.min_frame_points) and self.min_frame_points >= 3,
            'outlier_neighbours': is_whole(self.outlier_neighbours)
            and self.outlier_neighbours >= 2,
            'outlier_std_ratio': self.outlier_std_ratio > 0,
            'voxel_m': 0 < self.voxel_m <= 1,
            'final_std_ratio': self.final_std_ratio > 0,
            'wheel_zone_m': self.wheel_zone_m >= 0,
            'max_source_points': is_whole(self.max_source_points)
            and self.max_source_points >= 10,
            'reverse_check_m': self.reverse_check_m >= 0,
            'skip_edges': all(is_whole(k) and k >= 2 for k in self.skip_edges),
            'min_edge_fitness': 0 <= self.min_edge_fitness < 1,
            'prior_speed_sigma_mps': self.prior_speed_sigma_mps > 0,
            'prior_accel_sigma_mps2': self.prior_accel_sigma_mps2 > 0,
            'prior_lateral_sigma_m': self.prior_lateral_sigma_m > 0,
            'prior_height_sigma_m': self.prior_height_sigma_m > 0,
            'max_frames': is_whole(self.max_frames) and self.max_frames >= 1,
            'prior_yaw_sigma_deg': self.prior_yaw_sigma_deg > 0,
            'robust_scale': self.robust_scale > 0,
            'reskew_mps': self.reskew_mps >= 0,
            'centre_sigma_m': self.centre_sigma_m >= 0,
        }
        check_ranges(self, checks)


@dataclass(frozen=True)
class VehiclePass:
    """What reconstruction needs of a finished track: a ``VehicleObservation``'s content.

    Attributes:
        track_id: Track id, unique within a run.
        frames: The vehicle's points in each frame it was matched in, road frame, oldest
            first; a point's ``time`` is its offset from the frame's stamp [s].
        velocity_mps: The tracker's mean (vx, vy) over the pass, road frame [m/s].
        pass_time_ns: When the vehicle's centre crossed road x = 0 [ns].
        direction: +1 or -1 along road x.
        lateral_offset_m: Mean road y of the vehicle's centre [m].
        centres_m: (len(frames), 2) road x-y of the tracker's full box at each frame, or
            None: then the mean velocity alone guesses how far the vehicle moved between
            frames, which for one that stops and starts is off by metres.

    """

    track_id: int
    frames: tuple[Frame, ...] = field(repr=False)
    velocity_mps: tuple[float, float]
    pass_time_ns: int
    direction: int
    lateral_offset_m: float
    centres_m: FloatArray | None = field(default=None, repr=False)


@dataclass(frozen=True)
class VehicleModel:
    """One vehicle's frames merged: what ``lidar_fhwa_msgs/VehicleModel`` carries.

    Attributes:
        track_id: Track id of the pass it was built from.
        points: (N, 3) merged points, vehicle frame [m].
        point_frames: (N,) index into ``frame_stamps_ns`` of the frame each point came from.
        frame_stamps_ns: (F,) sensor time of each frame used, oldest first [ns].
        frame_poses: (F, 4, 4) per frame used: T_vehicle_road, mapping that frame's
            road-frame points into the vehicle frame.
        frames_dropped: Frames of the pass left out (too few points, none handed on by the
            tracker, failed registration).
        edge_fitness: (F-1,) inlier fraction of each adjacent-frame registration, in order.
        edge_rmse: (F-1,) inlier RMSE of each adjacent-frame registration [m].
        length_m, width_m: Extent along vehicle x and y [m].
        height_m: Top of the model above the ground [m].
        velocity_mps: Mean (vx, vy) over the pass, road frame [m/s].
        pass_time_ns: When the centre crossed road x = 0 [ns].
        direction: +1 or -1 along road x.
        lateral_offset_m: Mean road y of the centre [m].

    """

    track_id: int
    points: FloatArray = field(repr=False)
    point_frames: npt.NDArray[np.int32] = field(repr=False)
    frame_stamps_ns: npt.NDArray[np.int64] = field(repr=False)
    frame_poses: FloatArray = field(repr=False)
    frames_dropped: int
    edge_fitness: FloatArray = field(repr=False)
    edge_rmse: FloatArray = field(repr=False)
    length_m: float
    width_m: float
    height_m: float
    velocity_mps: tuple[float, float]
    pass_time_ns: int
    direction: int
    lateral_offset_m: float

    @property
    def frames_used(self) -> int:
        """Frames registered into the model."""
        return int(self.frame_stamps_ns.shape[0])

    @property
    def fitness(self) -> float:
        """Mean inlier fraction over the pose-graph edges (1 for a one-frame model)."""
        return float(self.edge_fitness.mean()) if self.edge_fitness.size else 1.0

    @property
    def rmse_m(self) -> float:
        """Mean inlier RMSE over the pose-graph edges [m] (0 for a one-frame model).

        A registration that slid along a flat side has a small RMSE all the same: see
        ``motion_residual_m``.
        """
        return float(self.edge_rmse.mean()) if self.edge_rmse.size else 0.0

    @property
    def motion_residual_m(self) -> float:
        """How far the registered track strays from driving at constant acceleration: the
        largest distance of a frame's position (the vehicle origin on the road) from a
        quadratic in time fitted to all of them [m]; 0 with three frames or fewer.

        A vehicle does not jump. Registrations that slid along a closed box's flat side
        left a 0.32 m step between two frames, and a box measured that much long; on the
        station passes that registered well it was under 0.015 m.
        """
        if self.frames_used <= 3:
            return 0.0
        times = (self.frame_stamps_ns - self.frame_stamps_ns[0]) * 1e-9
        positions = np.linalg.inv(self.frame_poses)[:, :2, 3]
        fitted = np.polynomial.polynomial.polyfit(times, positions, 2)
        offsets = positions - np.polynomial.polynomial.polyval(times, fitted).T
        return float(np.linalg.norm(offsets, axis=1).max())


def yaw_pose(yaw_rad: float, translation: Sequence[float]) -> FloatArray:
    """(4, 4) rigid transform: a turn about z by ``yaw_rad``, then ``translation``."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:3, 3] = translation
    return T


@dataclass(frozen=True)
class _Edge:
    """A relative pose between frames i < j: T_i_j as (x, y, z, yaw), with its weight."""

    i: int
    j: int
    pose: FloatArray
    sqrt_information: FloatArray
    fitness: float
    rmse_m: float


def reconstruct(vehicle_pass: VehiclePass,
                config: ReconstructionConfig = ReconstructionConfig()) -> VehicleModel:  # noqa: B008
    """Register a pass's frames into one model in the vehicle frame.

    Raises:
        ReconstructionError: If no frame of the pass has enough points, or
            ``centres_m`` is not one finite x-y a frame.

    """
    velocity = np.array([*vehicle_pass.velocity_mps, 0.0])
    tracked = vehicle_pass.centres_m
    if tracked is not None and (np.shape(tracked) != (len(vehicle_pass.frames), 2)
                                or not np.isfinite(tracked).all()):
        msg = (f'Track {vehicle_pass.track_id}: centres_m must be ({len(vehicle_pass.frames)}, '
               f'2) finite x-y, one per frame, got shape {np.shape(tracked)}')
        raise ReconstructionError(msg)
    if tracked is not None and config.centre_sigma_m > 0:
        all_times = np.array([f.stamp_ns - vehicle_pass.frames[0].stamp_ns
                              for f in vehicle_pass.frames], np.float64) * 1e-9
        tracked = _smoothed_track(all_times, np.asarray(tracked, np.float64), config)
    # 1. The frames with enough points (thinned when the vehicle crawls).
    kept = _usable_frames(vehicle_pass.frames, config)
    if not kept:
        msg = (f'Track {vehicle_pass.track_id}: none of its {len(vehicle_pass.frames)} frames '
               f'has {config.min_frame_points} finite points')
        raise ReconstructionError(msg)
    frames = [vehicle_pass.frames[k] for k in kept]
    stamps = np.array([f.stamp_ns for f in frames], np.int64)
    times = (stamps - stamps[0]) * 1e-9
    reference = len(frames) // 2
    motion = np.tile(velocity, (len(frames), 1))
    poses = None
    swept = [_swept_points(frame) for frame in frames]
    outliers_kept: list[npt.NDArray[np.int64]] = []
    # The tracker's velocity is a mean, so the first pass de-skews each sweep (0.1 s: 2 m at
    # 20 m/s) with it; where the motion it registers differs, a second pass de-skews with that.
    for refining in (False, True):
        # 2. Each frame de-skewed to its stamp, cleaned of outliers (found once), and centred
        #    on its own centroid: a frame's yaw then turns it about itself, not about the road
        #    origin 30 m away, where a small turn would swing it sideways.
        deskewed = [xyz - offsets[:, None] * v for (xyz, offsets), v
                    in zip(swept, motion, strict=True)]
        outliers_kept = outliers_kept or [
            _inliers(c, config.outlier_neighbours, config.outlier_std_ratio)[0]
            for c in deskewed]
        clouds = [c[keep] for c, keep in zip(deskewed, outliers_kept, strict=True)]
        centres = np.array([c.mean(axis=0) for c in clouds])
        clouds = [c - centre for c, centre in zip(clouds, centres, strict=True)]
        wheels = [_wheel_zone(c, keep, config.wheel_zone_m) - centre for c, keep, centre
                  in zip(deskewed, outliers_kept, centres, strict=True)]
        if poses is None:
            # Where the vehicle was at each frame, as far as the tracker knows: its box's
            # centre if it handed one over (a queue's stops included), else the mean motion.
            # (30 frames of a 68 s stop-and-go pass: a 15.8 m truck came out 86 m long.)
            # And how far it had turned: a box centre's track bends with the road, where
            # the yaw prior alone, about no turn, held a 300 m curve's frames to half of it.
            if tracked is None:
                track = velocity * (times - times[reference])[:, None]
                turn = np.zeros(len(kept))
            else:
                track = np.column_stack([tracked[kept], np.zeros(len(kept))])
                # A track smoothed onto a straight line (the station's) has no turn to give.
                turn = (np.zeros(len(kept)) if config.centre_sigma_m > 0
                        else _track_headings(tracked[kept], velocity))
            poses = _track_poses(centres - track, turn[reference] - turn, reference)
        # 3. Adjacent frames registered pairwise, with skip edges to bridge a bad one; the
        #    second pass starts close, so it skips the coarse stage.
        sparse = [voxel_downsample(c, config.registration.fine_voxel_m) for c in clouds]
        edges = [edge for i in range(len(clouds)) for step in (1, *config.skip_edges)
                 if i + step < len(clouds)
                 and (edge := _register(i, i + step, sparse, centres, poses, refining, config))
                 is not None]
        # 4. One 4-DoF pose graph over all frames, the middle one held, the last motion a prior.
        poses = _optimise_pose_graph(edges, poses, centres, times, reference, config)
        registered = _frame_velocities(poses, centres, times, velocity)
        if np.median(np.linalg.norm(registered - motion, axis=1)) < config.reskew_mps:
            break
        motion = registered
    # 5. Merged in the reference frame, then expressed in the vehicle frame.
    merged, sources = _merge(clouds, poses, centres[reference])
    merged, sources, outline = _clean(merged, sources, config)
    wheel_points, wheel_sources = _supported(*_merge(wheels, poses, centres[reference]),
                                             merged, config)
    # The registered motion, not the tracker's velocity, is the direction of travel: box
    # centres of a vehicle entering a close sensor's view drift sideways, and at the
    # inspection station a heading from them turned a trailer 7 degrees in its model.
    travel = registered.mean(axis=0)
    heading = travel if travel @ velocity > 0 else velocity
    own, own_outline = _own_parts(np.concatenate([merged, wheel_points]),
                                  np.concatenate([sources, wheel_sources]), outline, heading)
    own_model, own_wheels = own[:len(merged)], own[len(merged):]
    merged, sources, outline = merged[own_model], sources[own_model], outline[own_outline]
    wheel_points, wheel_sources = wheel_points[own_wheels], wheel_sources[own_wheels]
    T_vehicle_ref = _vehicle_frame(outline, heading)
    outline = outline @ T_vehicle_ref[:3, :3].T + T_vehicle_ref[:3, 3]
    wheel_points = wheel_points @ T_vehicle_ref[:3, :3].T + T_vehicle_ref[:3, 3]
    # Wheels lie within the body's length: a low ghost a misregistered far frame leaves
    # off an end does not.
    within = ((wheel_points[:, 0] >= outline[:, 0].min())
              & (wheel_points[:, 0] <= outline[:, 0].max()))
    points = np.concatenate([merged @ T_vehicle_ref[:3, :3].T + T_vehicle_ref[:3, 3],
                             wheel_points[within]])
    sources = np.concatenate([sources, wheel_sources[within]])
    lift = _lift_onto_wheels(points)
    points[:, 2] += lift
    T_vehicle_ref = yaw_pose(0.0, (0.0, 0.0, lift)) @ T_vehicle_ref
    adjacent = [e for e in edges if e.j == e.i + 1]
    extent = np.ptp(outline, axis=0)
    return VehicleModel(
        track_id=vehicle_pass.track_id, points=points, point_frames=sources,
        frame_stamps_ns=stamps,
        frame_poses=np.stack([T_vehicle_ref @ yaw_pose(0.0, centres[reference]) @ _matrix(p)
                              @ yaw_pose(0.0, -centre)
                              for p, centre in zip(poses, centres, strict=True)]),
        frames_dropped=len(vehicle_pass.frames) - len(clouds),
        edge_fitness=np.array([e.fitness for e in adjacent]),
        edge_rmse=np.array([e.rmse_m for e in adjacent]),
        length_m=float(extent[0]), width_m=_width(outline, points),
        height_m=float(max(points[:, 2].max(), 0.0)),
        velocity_mps=vehicle_pass.velocity_mps, pass_time_ns=vehicle_pass.pass_time_ns,
        direction=vehicle_pass.direction, lateral_offset_m=vehicle_pass.lateral_offset_m)


def _usable_frames(frames: Sequence[Frame], config: ReconstructionConfig) -> list[int]:
    """Indices of the frames dense enough to register, at most ``max_frames`` of them."""
    counts = np.array([np.isfinite(_xyz(f.points)).all(axis=1).sum() for f in frames], int)
    if not counts.size:
        return []
    return spread_frames(counts, config.max_frames,
                         max(config.min_frame_points, config.min_peak_share * counts.max()))


SMOOTHING_ITERATIONS = 8
"""Reweightings of the track smoothing: the Cauchy weights settle within a few."""


def _smoothed_track(times: FloatArray, centres: FloatArray, config: ReconstructionConfig,
                    ) -> FloatArray:
    """The tracker's box centres as a smooth, robust track: road x under the acceleration
    prior, road y on a straight line, Cauchy-weighted against outliers.

    A box centre is placed from whichever end of the vehicle shows, so it strays: for a
    17 m truck crawling past the station's sensors, by 0.2-0.6 m along the road where an
    end entered or left the view, and by up to 2 m sideways at the view's edges, where only
    a corner shows. The prior edges of the pose graph passed those on as motion, and the
    truck's rear half came out doubled, 0.08 m sideways. Smoothing along x keeps a queue's
    stops and starts; across, a vehicle in one lane holds its line over the pass.
    """
    count = len(times)
    if count < 3:
        return centres.copy()
    # Our own rather than scipy's make_smoothing_spline: the penalty here is the pose graph's
    # own acceleration prior, in m/s^2 against a centre's spread in m, where the spline takes
    # one unitless lambda. Second differences over the uneven frame times: the acceleration
    # at each inner frame.
    accel = np.zeros((count - 2, count))
    for row, k in enumerate(range(1, count - 1)):
        before, after = max(times[k] - times[k - 1], 1e-3), max(times[k + 1] - times[k], 1e-3)
        weight = 1.0 / (config.prior_accel_sigma_mps2 * (before + after) / 2)
        accel[row, k - 1:k + 2] = weight * np.array([1 / before, -1 / before - 1 / after,
                                                      1 / after])
    line = np.column_stack([np.ones(count), times - times.mean()])
    smoothed = np.empty_like(centres)
    for axis, design in ((0, None), (1, line)):
        measured = centres[:, axis]
        weights = np.ones(count)
        for _ in range(SMOOTHING_ITERATIONS):
            w = weights / config.centre_sigma_m
            if design is None:
                normal = np.diag(w * w) + accel.T @ accel
                fitted = np.linalg.solve(normal, w * w * measured)
            else:
                fitted = design @ np.linalg.lstsq(design * w[:, None], w * measured,
                                                  rcond=None)[0]
            residual = (fitted - measured) / (config.centre_sigma_m * config.robust_scale)
            weights = 1.0 / np.sqrt(1.0 + residual * residual)
        smoothed[:, axis] = fitted
    return smoothed


def _track_headings(track: FloatArray, velocity: FloatArray) -> FloatArray:
    """Each frame's heading along a tracked path [rad], from the tracker's direction.

    The path's offset across that direction is fitted as a quadratic in the distance along
    it (a circle's arc, over one pass), Cauchy-weighted against a box centre that strays
    where only a corner shows. A path shorter than `MIN_TURN_PATH_M` turns nowhere.
    """
    speed = float(np.hypot(velocity[0], velocity[1]))
    if speed == 0 or len(track) < 3:
        return np.zeros(len(track))
    along = velocity[:2] / speed
    relative = track - track.mean(axis=0)
    s, offset = relative @ along, relative @ np.array([-along[1], along[0]])
    if np.ptp(s) < MIN_TURN_PATH_M:
        return np.zeros(len(track))
    design = np.column_stack([np.ones(len(s)), s, s * s])
    weights = np.ones(len(s))
    for _ in range(SMOOTHING_ITERATIONS):
        coefficients = np.linalg.lstsq(design * weights[:, None], weights * offset,
                                       rcond=None)[0]
        residual = (design @ coefficients - offset) / TRACK_OUTLIER_M
        weights = 1.0 / np.sqrt(1.0 + residual * residual)
    return np.arctan(coefficients[1] + 2 * coefficients[2] * s)


MIN_TURN_PATH_M = 5.0
TRACK_OUTLIER_M = 0.1
"""A box centre this far off the fitted path counts half (Cauchy weights)."""


def _track_poses(offsets: FloatArray, yaws: FloatArray, reference: int) -> FloatArray:
    """(F, 4) poses taking each frame's centred cloud onto the reference's, for a vehicle
    that moved along a track and turned about it.

    ``offsets`` are each frame's centroid less its track point; turned by its yaw about
    that point, a frame lands on the reference.
    """
    c, s = np.cos(yaws), np.sin(yaws)
    turned = np.column_stack([c * offsets[:, 0] - s * offsets[:, 1],
                              s * offsets[:, 0] + c * offsets[:, 1], offsets[:, 2]])
    poses = np.zeros((len(offsets), 4))
    poses[:, :3] = turned - offsets[reference]
    poses[:, 3] = yaws
    return poses


def _wheel_zone(xyz: FloatArray, inliers: npt.NDArray[np.int64], height_m: float) -> FloatArray:
    """The points a frame's outlier test dropped that lie low enough to be wheels."""
    dropped = np.ones(len(xyz), bool)
    dropped[inliers] = False
    return xyz[dropped & (xyz[:, 2] < height_m)]


def _xyz(points: npt.NDArray[np.void]) -> FloatArray:
    return np.stack([points['x'], points['y'], points['z']], axis=1).astype(np.float64)


def _swept_points(frame: Frame) -> tuple[FloatArray, FloatArray]:
    """A frame's finite points and each one's time offset from the stamp [m, s]."""
    xyz = _xyz(frame.points)
    finite = np.isfinite(xyz).all(axis=1)
    return xyz[finite], frame.points['time'][finite].astype(np.float64)


def _frame_velocities(poses: FloatArray, centres: FloatArray, times: FloatArray,
                      fallback: FloatArray) -> FloatArray:
    """(F, 3) road velocity at each frame, from the registered poses [m/s]."""
    if len(times) < 2:
        return fallback[None, :].copy()
    # A frame's pose moves its centred points to the reference time, so the vehicle's
    # position runs as centre minus the pose's shift.
    velocity = np.gradient(centres - poses[:, :3], times, axis=0)
    velocity[:, 2] = 0.0
    return velocity


def _neighbour_distances(xyz: FloatArray, neighbours: int) -> FloatArray | None:
    """Each point's mean distance to its ``neighbours`` nearest points, itself among them
    (as Open3D's statistical outlier removal counts), or None with too few points."""
    import open3d as o3d  # noqa: PLC0415 (a second to import: only where models are built)

    neighbours = min(neighbours, len(xyz) - 1)
    if neighbours < 2:
        return None
    points = o3d.core.Tensor(np.ascontiguousarray(xyz))
    search = o3d.core.nns.NearestNeighborSearch(points)
    search.knn_index()
    _, squared = search.knn_search(points, neighbours)
    return np.sqrt(squared.numpy()).mean(axis=1)


def _inliers(xyz: FloatArray, neighbours: int, *std_ratios: float,
             ) -> tuple[npt.NDArray[np.int64], ...]:
    """Indices of the points that pass statistical outlier removal at each of ``std_ratios``:
    a mean neighbour distance under the cloud's mean plus that many standard deviations.

    Open3D's ``remove_statistical_outlier`` gives the same points (checked on whole truck
    models), but searches the neighbours again for each ratio: the merged model asks two,
    and its search is a quarter of a truck's reconstruction.
    """
    distances = _neighbour_distances(xyz, neighbours)
    if distances is None:
        return tuple(np.arange(len(xyz)) for _ in std_ratios)
    mean, spread = distances.mean(), distances.std(ddof=1)
    return tuple(np.flatnonzero((distances > 0) & (distances < mean + ratio * spread))
                 for ratio in std_ratios)


def _merge(clouds: Sequence[FloatArray], poses: FloatArray, origin: FloatArray,
           ) -> tuple[FloatArray, npt.NDArray[np.int32]]:
    """Centred frames into the reference frame, with each point's frame index."""
    merged = np.concatenate([_apply(poses[i], cloud) for i, cloud in enumerate(clouds)])
    sources = np.concatenate([np.full(len(c), i, np.int32) for i, c in enumerate(clouds)])
    return merged + origin, sources


def _clean(xyz: FloatArray, sources: npt.NDArray[np.int32], config: ReconstructionConfig,
           ) -> tuple[FloatArray, npt.NDArray[np.int32], FloatArray]:
    """One point per voxel (the first, so it keeps its frame), then outlier removal twice.

    The model's points pass a looser test than each frame did: at 2 sigma, in the dense
    merged cloud, it took the sparse wheel bottoms and roof edges (a trailer came out 0.25 m
    low, its wheels 0.16 m off the ground). The outline, which gives the length and width,
    passes the strict one: it drops the sparse ghosts that a misregistered far frame leaves
    off the ends (a box truck came out 0.23 m long at 4 sigma).
    """
    xyz, sources = _voxel_first(xyz, sources, config.voxel_m)
    strict, keep = _inliers(xyz, config.outlier_neighbours, config.outlier_std_ratio,
                            config.final_std_ratio)
    outline = xyz[strict]
    return xyz[keep], sources[keep], outline


FAR_SIDE_SHARE = 0.5
"""The strict outline's width counts where it spans at least this share of the model's."""


def _width(outline: FloatArray, points: FloatArray) -> float:
    """Extent across the vehicle [m]: the strict outline's, unless it spans under
    :data:`FAR_SIDE_SHARE` of the model's points.

    The strict test keeps dense surfaces. Where the far side shows only in sparse end faces,
    it keeps the near side alone: the sample bag's far-lane box truck, 2 s in view and
    partly hidden by a car, came out 0.58 m wide where its model spans 2.39 m. On simulated
    single passes the outline spans 0.70-1.0 of the model (seed 11's 140 and 273 of seed
    14's, motorcycles the least), and keeps its width.
    """
    across = float(np.ptp(outline[:, 1]))
    model = float(np.ptp(points[:, 1]))
    return across if across >= FAR_SIDE_SHARE * model else model


PART_CELL_M = 0.5
"""Cells of the parts test: a part is the points of cells that touch (diagonals too), so
gaps under about a cell join: a tractor and its trailer, a car and its drawbar."""
PART_FRAME_SHARE = 0.2
"""A part seen in fewer of the model's frames than this share is another object's."""


def _own_parts(xyz: FloatArray, sources: npt.NDArray[np.int32], outline: FloatArray,
               velocity: FloatArray) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.bool_]]:
    """Which points belong to the vehicle's own parts: of ``xyz``, and of ``outline`` (some
    of ``xyz``).

    The tracker may hand over a frame or two holding a neighbour's points too (2 frames of
    30 held an object 6.6 m off a box truck's side, in heavy traffic: the truck came out
    6.75 m wide). A vehicle's parts show in many of its frames, and lie ahead of or behind
    each other: a part seen in few frames is another object's only where it lies wholly
    beside the largest part, which is always the vehicle's own (a far lane's flatbed deck,
    seen in few frames apart from its tractor, lost 9.5 m).
    """
    if not len(xyz):
        return np.ones(0, np.bool_), np.ones(len(outline), np.bool_)
    origin = xyz.min(axis=0)
    cells = np.floor((xyz - origin) / PART_CELL_M).astype(np.int64)
    occupied = np.zeros(cells.max(axis=0) + 1, np.bool_)
    occupied[tuple(cells.T)] = True
    labels, count = ndimage.label(occupied, structure=np.ones((3, 3, 3)))
    if count < 2:
        return np.ones(len(xyz), np.bool_), np.ones(len(outline), np.bool_)
    part = labels[tuple(cells.T)]
    # The frames each part shows in: one integer per (part, frame), a 1-D unique.
    frames = int(sources.max()) + 1
    seen = np.unique(part.astype(np.int64) * frames + sources) // frames
    share = np.bincount(seen, minlength=count + 1) / len(np.unique(sources))
    heading = velocity[:2] / max(float(np.linalg.norm(velocity[:2])), 1e-9)
    across = xyz[:, :2] @ np.array([-heading[1], heading[0]])
    index = np.arange(count + 1)
    first = np.asarray(ndimage.minimum(across, part, index))
    last = np.asarray(ndimage.maximum(across, part, index))
    main = int(np.argmax(np.bincount(part, minlength=count + 1)))
    beside = (first > last[main]) | (last < first[main])
    own = (share >= PART_FRAME_SHARE) | ~beside
    at = np.floor((outline - origin) / PART_CELL_M).astype(np.int64)
    return own[part], own[labels[tuple(at.T)]]


def _supported(wheels: FloatArray, sources: npt.NDArray[np.int32], model: FloatArray,
               config: ReconstructionConfig) -> tuple[FloatArray, npt.NDArray[np.int32]]:
    """The wheel zone's points with neighbours of their own, in it or in the model.

    They stay out of the model's outlier tests, whose thresholds their sparse scan lines
    would loosen (a dump truck came out 0.26 m long with them).
    """
    if not len(wheels):
        return wheels, sources
    wheels, sources = _voxel_first(wheels, sources, config.voxel_m)
    # Only the model's points low enough to be a wheel point's neighbour go into the tree:
    # a truck's model holds ten times more above.
    low = model[model[:, 2] < wheels[:, 2].max() + WHEEL_NEIGHBOUR_M]
    near = cKDTree(np.concatenate([low, wheels])).query_ball_point(
        wheels, WHEEL_NEIGHBOUR_M, return_length=True)
    supported = near > WHEEL_NEIGHBOURS  # itself included
    return wheels[supported], sources[supported]


WHEEL_NEIGHBOUR_M = 0.05
WHEEL_NEIGHBOURS = 3
"""A wheel-zone point is kept with this many others this close: a wheel seen in several
frames is, a stray return is not."""


def _voxel_first(xyz: FloatArray, sources: npt.NDArray[np.int32], voxel_m: float,
                 ) -> tuple[FloatArray, npt.NDArray[np.int32]]:
    """The first point of each voxel, in their order."""
    cells = np.floor(xyz / voxel_m).astype(np.int64)
    cells -= cells.min(axis=0)
    span = cells.max(axis=0) + 1
    # One integer per voxel: a 1-D unique is several times faster than np.unique(axis=0).
    _, first = np.unique((cells[:, 0] * span[1] + cells[:, 1]) * span[2] + cells[:, 2],
                         return_index=True)
    first.sort()
    return xyz[first], sources[first]


def _register(i: int, j: int, clouds: Sequence[FloatArray], centres: FloatArray,
              poses: FloatArray, refining: bool, config: ReconstructionConfig,
              ) -> _Edge | None:
    """Frame j registered onto frame i, started from their poses so far; None if it failed,
    or if registered the other way it lands elsewhere (``reverse_check_m``).
    """
    guess = _matrix(_between(poses[i:i + 1], poses[j:j + 1])[0])
    try:
        result = _registered(clouds[j], clouds[i], guess, refining, config)
        if result.fitness < config.min_edge_fitness:
            return None
        if config.reverse_check_m > 0:
            # A pair whose only features along the road are the wheels can hold two minima
            # 0.3 m apart; the two directions then settle in different ones.
            back = _registered(clouds[i], clouds[j], np.linalg.inv(guess), refining, config)
            loop = result.T_target_source @ back.T_target_source
            if float(np.hypot(*loop[:2, 3])) > config.reverse_check_m:
                return None
    except CoreError:
        return None
    # Point residuals are far from independent (one surface, one scan pattern), so the raw
    # information over-trusts dense frames: scaled to a per-point mean (each point-to-plane
    # inlier adds a unit normal's n n^T, so the translation block's trace counts them), and
    # the point noise taken no smaller than the registration's own RMSE.
    inliers = max(float(np.trace(result.information[:3, :3])), 1e-9)
    noise = max(result.rmse_m, MIN_POINT_NOISE_M)
    information = result.information / inliers * EFFECTIVE_POINTS / noise ** 2
    # Views far apart see the vehicle's features (wheels, edges) along different scan lines:
    # registered across a 6 m gap, a box truck's side came out 0.25 m off from the true start.
    # The clouds are centred: the vehicle moved by the centroids' shift less the translation.
    moved = float(np.hypot(*(centres[j] - centres[i] - result.T_target_source[:3, 3])[:2]))
    information *= math.exp(-(moved / VIEW_CHANGE_M) ** 2)
    return _Edge(i, j, _pose_of(result.T_target_source), _sqrt_information(information),
                 result.fitness, result.rmse_m)


def _registered(source: FloatArray, target: FloatArray, guess: FloatArray, refining: bool,
                config: ReconstructionConfig) -> RegistrationResult:
    """``source`` registered onto ``target``; refining, only the fine stage runs (the poses
    are already close)."""
    # The E-step's cost grows with the source; every target point stays, so the mixture
    # keeps the whole surface.
    source = source[::max(1, len(source) // config.max_source_points)]
    if refining:
        return filterreg(source=source, target=target, init=guess,
                         config=config.registration.fine)
    return ground_constrained_registration(source=source, target=target, init=guess,
                                           config=config.registration)


EFFECTIVE_POINTS = 20.0
"""Independent points a registration is worth, whatever its size: a guess, kept in one place."""
VIEW_CHANGE_M = 3.0
"""How far apart two views may be before their registration is trusted much less [m]."""
MIN_POINT_NOISE_M = 0.01
"""The sensor's range noise: no registration is trusted beyond it."""


def _sqrt_information(information: FloatArray) -> FloatArray:
    """L with L.T @ L = information, so that |L r|^2 is the edge's squared error."""
    symmetric = (information + information.T) / 2
    values, vectors = np.linalg.eigh(symmetric)
    return (vectors * np.sqrt(np.clip(values, 0.0, None))).T


def _optimise_pose_graph(edges: Sequence[_Edge], guess: FloatArray, centres: FloatArray,
                         times: FloatArray, reference: int, config: ReconstructionConfig,
                         ) -> FloatArray:
    """(F, 4) pose (x, y, z, yaw) of each frame in the reference frame.

    A small 4-DoF least-squares graph of our own, not Open3D's: its pose graph is 6-DoF, and
    the ground constraint (no roll, no pitch) would only hold after the fact. The motion
    between adjacent frames in ``guess`` enters as a prior edge, weighted per axis: along the
    direction of travel by the speed's spread times the interval, across it, in height and
    in yaw by fixed spreads. Where a flat side leaves a registration blind along the road,
    the prior holds it.
    """
    count = len(times)
    if count == 1:
        return guess.copy()
    start = _chained(edges, guess, reference)
    prior_i = np.arange(count - 1)
    prior_poses = _between(guess[:-1], guess[1:])
    prior_sqrt = np.zeros((count - 1, 4, 4))
    for k, dt in enumerate(np.diff(times)):
        heading = math.atan2(-prior_poses[k, 1], -prior_poses[k, 0])
        c, s = math.cos(heading), math.sin(heading)
        travel_axes = np.array([[c, s, 0, 0], [-s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])
        sigmas = [config.prior_speed_sigma_mps * max(dt, 1e-3), config.prior_lateral_sigma_m,
                  config.prior_height_sigma_m, math.radians(config.prior_yaw_sigma_deg)]
        prior_sqrt[k] = np.diag(1.0 / np.array(sigmas)) @ travel_axes
    edge_i = np.concatenate([prior_i, [e.i for e in edges]]).astype(np.int64)
    edge_j = np.concatenate([prior_i + 1, [e.j for e in edges]]).astype(np.int64)
    measured = np.concatenate([prior_poses, np.array([e.pose for e in edges]).reshape(-1, 4)])
    weights = np.concatenate([prior_sqrt,
                              np.array([e.sqrt_information for e in edges]).reshape(-1, 4, 4)])
    smooth = _smooth_motion(centres, times, config.prior_accel_sigma_mps2)
    return _gauss_newton(start, edge_i, edge_j, measured, weights, smooth, reference,
                         config.robust_scale)


def _chained(edges: Sequence[_Edge], guess: FloatArray, reference: int) -> FloatArray:
    """Poses from chaining the adjacent registrations (the guess's step where one failed).

    The robust weights need a start near the registrations' consensus: started from the
    tracker's mean velocity, a vehicle that stopped in view has every registration many
    sigmas off, faded out, and the prior wins.
    """
    steps = _between(guess[:-1], guess[1:])
    for edge in edges:
        if edge.j == edge.i + 1:
            steps[edge.i] = edge.pose
    poses = np.zeros_like(guess)
    for k, step in enumerate(steps):
        poses[k + 1] = _compose(poses[k:k + 1], step[None])[0]
    origin = np.tile(poses[reference], (len(poses), 1))
    return _between(origin, poses)


def _smooth_motion(centres: FloatArray, times: FloatArray, sigma_mps2: float,
                   ) -> tuple[FloatArray, FloatArray]:
    """The smooth-motion prior as a linear residual D x + d over the flattened poses.

    The vehicle's position at frame k is its centroid less the pose's shift (s = c - t); the
    change of velocity between consecutive intervals, over its spread, is the residual. It
    lets the registrations that see the vehicle's ends fix its speed, and carries that speed
    through the frames beside the sensor, where only a flat side shows.
    """
    count = len(times)
    rows = max(count - 2, 0)
    D = np.zeros((3 * rows, 4 * count))
    d = np.zeros(3 * rows)
    for row, k in enumerate(range(1, count - 1)):
        before, after = times[k] - times[k - 1], times[k + 1] - times[k]
        weight = 1.0 / (sigma_mps2 * max((before + after) / 2, 1e-3))
        coefficients = {k - 1: 1 / max(before, 1e-3), k: -1 / max(before, 1e-3)
                        - 1 / max(after, 1e-3), k + 1: 1 / max(after, 1e-3)}
        for frame, coefficient in coefficients.items():
            for axis in range(3):
                D[3 * row + axis, 4 * frame + axis] = -weight * coefficient
                d[3 * row + axis] += weight * coefficient * centres[frame, axis]
    return D, d


PLAIN_ITERATIONS = 3


def _gauss_newton(poses: FloatArray, edge_i: npt.NDArray[np.int64],
                  edge_j: npt.NDArray[np.int64], measured: FloatArray, weights: FloatArray,
                  smooth: tuple[FloatArray, FloatArray], reference: int, robust_scale: float,
                  iterations: int = 20) -> FloatArray:
    """Cauchy-weighted Gauss-Newton (iteratively reweighted) over the pose graph, the
    reference pose held.

    Written out rather than scipy's least_squares: the graph is small (4 F unknowns) and
    its Jacobian has a closed form, where least_squares' finite differences took seconds.
    """
    poses = poses.copy()
    count = len(poses)
    free = np.ones(4 * count, bool)
    free[4 * reference:4 * reference + 4] = False
    for iteration in range(iterations):
        # The first iterations are plain least squares: robust weights taken at the start
        # would lock in whatever the chained start got wrong.
        scale = robust_scale if iteration >= PLAIN_ITERATIONS else np.inf
        error, d_i, d_j = _between_jacobians(poses[edge_i], measured, poses[edge_j])
        r = np.einsum('kab,kb->ka', weights, error)
        J_i, J_j = weights @ d_i, weights @ d_j
        # Cauchy, not Huber: Huber still lets an 8-sigma edge pull with 3/8 of its weight;
        # with Cauchy it keeps 1/8, and the smooth-motion prior carries the gap instead.
        w = 1.0 / (1.0 + np.square(r).sum(axis=1) / scale ** 2)
        H = np.zeros((count, 4, count, 4))
        g = np.zeros((count, 4))
        for ends_a, J_a in ((edge_i, J_i), (edge_j, J_j)):
            np.add.at(g, ends_a, w[:, None] * np.einsum('kba,kb->ka', J_a, r))
            for ends_b, J_b in ((edge_i, J_i), (edge_j, J_j)):
                np.add.at(H, (ends_a, slice(None), ends_b),
                          w[:, None, None] * np.einsum('kca,kcb->kab', J_a, J_b))
        # The smooth-motion rows get the same weights, per frame: a vehicle that brakes
        # hard is many sigmas off the prior, and its registrations must carry it.
        D, d = smooth
        r_smooth = (D @ poses.ravel() + d).reshape(-1, 3)
        w_smooth = np.repeat(1.0 / (1.0 + np.square(r_smooth).sum(axis=1) / scale ** 2), 3)
        H = H.reshape(4 * count, 4 * count) + D.T @ (w_smooth[:, None] * D)
        g = g.ravel() + D.T @ (w_smooth * r_smooth.ravel())
        step = np.zeros(4 * count)
        step[free] = np.linalg.solve(H[np.ix_(free, free)] + 1e-9 * np.eye(free.sum()),
                                     -g[free])
        poses += step.reshape(count, 4)
        if np.abs(step).max() < 1e-6 and iteration >= PLAIN_ITERATIONS:
            break
    return poses


def _between_jacobians(a: FloatArray, m: FloatArray, b: FloatArray,
                       ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """e = inverse(a @ m) @ b for (K, 4) poses, with de/da and de/db, each (K, 4, 4)."""
    predicted = _compose(a, m)
    error = _between(predicted, b)
    phi = predicted[:, 3]
    c, s = np.cos(phi), np.sin(phi)
    R_t = np.stack([np.stack([c, s], -1), np.stack([-s, c], -1)], -2)       # R(-phi)
    dR_t = np.stack([np.stack([-s, c], -1), np.stack([-c, -s], -1)], -2)    # d R(-phi) / d phi
    ca, sa = np.cos(a[:, 3]), np.sin(a[:, 3])
    dR_a = np.stack([np.stack([-sa, -ca], -1), np.stack([ca, -sa], -1)], -2)  # d R(a) / d a
    gap = (b[:, :2] - predicted[:, :2])[..., None]
    d_b = np.zeros((len(a), 4, 4))
    d_b[:, :2, :2] = R_t
    d_b[:, 2, 2] = d_b[:, 3, 3] = 1.0
    d_a = np.zeros((len(a), 4, 4))
    d_a[:, :2, :2] = -R_t
    d_a[:, :2, 3] = (dR_t @ gap - R_t @ (dR_a @ m[:, :2, None]))[..., 0]
    d_a[:, 2, 2] = d_a[:, 3, 3] = -1.0
    return error, d_a, d_b


def _compose(a: FloatArray, b: FloatArray) -> FloatArray:
    """a then b, for (K, 4) poses (x, y, z, yaw): the transform a @ b."""
    c, s = np.cos(a[:, 3]), np.sin(a[:, 3])
    out = np.empty_like(a)
    out[:, 0] = a[:, 0] + c * b[:, 0] - s * b[:, 1]
    out[:, 1] = a[:, 1] + s * b[:, 0] + c * b[:, 1]
    out[:, 2] = a[:, 2] + b[:, 2]
    out[:, 3] = a[:, 3] + b[:, 3]
    return out


def _between(a: FloatArray, b: FloatArray) -> FloatArray:
    """inverse(a) @ b for (K, 4) poses, yaw wrapped to (-pi, pi]."""
    c, s = np.cos(a[:, 3]), np.sin(a[:, 3])
    dx, dy = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]
    out = np.empty_like(a)
    out[:, 0] = c * dx + s * dy
    out[:, 1] = -s * dx + c * dy
    out[:, 2] = b[:, 2] - a[:, 2]
    out[:, 3] = np.angle(np.exp(1j * (b[:, 3] - a[:, 3])))
    return out


def _pose_of(T: FloatArray) -> FloatArray:
    """(x, y, z, yaw) of a 4x4 transform (any roll or pitch in it is dropped)."""
    return np.array([T[0, 3], T[1, 3], T[2, 3], math.atan2(T[1, 0], T[0, 0])])


def _matrix(pose: FloatArray) -> FloatArray:
    return yaw_pose(float(pose[3]), pose[:3])


def _apply(pose: FloatArray, xyz: FloatArray) -> FloatArray:
    T = _matrix(pose)
    return xyz @ T[:3, :3].T + T[:3, 3]


def _lift_onto_wheels(points: FloatArray) -> float:
    """How far to lift a model whose wheels stand below the road frame's ground [m].

    The road frame's ground is the plane the sensor was calibrated on; a far carriageway
    that falls away beyond the median's crown lies below it (0.08 m and 0.21 m in the two
    far lanes of the simulated highway, where fuel tanks 0.1 m above the plane were read
    as wheels). Where two wheels' lowest points lie below the plane, the road there does,
    and the model is lifted until the higher of the two lies on it. A road above the
    plane is not lowered onto: a near lane's wheel bottoms are often not seen at all.
    """
    _, envelope = lower_envelope(points, AxleConfig.bin_m)
    if np.isnan(envelope).all():
        return 0.0
    envelope = np.where(np.isnan(envelope), np.nanmax(envelope), envelope)
    bottoms = np.sort(envelope[wheel_valleys(envelope)])
    return float(max(-bottoms[1], 0.0)) if len(bottoms) >= 2 else 0.0


def _vehicle_frame(xyz: FloatArray, velocity: FloatArray) -> FloatArray:
    """T_vehicle_ref: x along the direction of travel, origin on the ground below the centre."""
    heading = math.atan2(velocity[1], velocity[0]) if np.any(velocity[:2]) else 0.0
    turn = yaw_pose(-heading, (0.0, 0.0, 0.0))
    turned = xyz @ turn[:3, :3].T
    centre = (turned.min(axis=0) + turned.max(axis=0)) / 2
    return yaw_pose(0.0, (-centre[0], -centre[1], 0.0)) @ turn
