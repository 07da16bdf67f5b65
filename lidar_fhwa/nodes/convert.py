"""Core values to and from lidar_fhwa_msgs (rclpy message classes): nothing else."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
from builtin_interfaces.msg import Duration as DurationMsg
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, Pose, Quaternion, Vector3
from lidar_fhwa_msgs.msg import (
    CarriageInspection,
    DetectedObject,
    OversizeAlarm,
    Track,
    VehicleClassification,
    VehicleObservation,
)
from lidar_fhwa_msgs.msg import VehicleModel as VehicleModelMsg
from scipy.spatial.transform import Rotation
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker

from lidar_fhwa.core.classification import VehicleClass
from lidar_fhwa.core.inspection import CarriageMeasurement
from lidar_fhwa.core.objects import Detection, OrientedBox
from lidar_fhwa.core.profile import LowerProfile
from lidar_fhwa.core.reconstruction import VehicleModel, VehiclePass
from lidar_fhwa.core.size_limits import OversizeAlarm as Alarm
from lidar_fhwa.core.tracking import TrackSnapshot, TrackState, VehicleTrack
from lidar_fhwa.io import POINT_DTYPE, Frame, to_point_frame
from lidar_fhwa.io.model_points import model_points, split_model_points
from lidar_fhwa.io.pointcloud2 import MessageTypes, array_to_pointcloud2, pointcloud2_to_array


class MessageError(ValueError):
    """A message holds what no core value can be made of (the sender's bug, or a foreign one)."""


def stamp_msg(stamp_ns: int) -> Time:
    return Time(sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000)


def diagnostics_msg(stamp: Time, name: str, values: dict[str, object], *, warn: bool,
                    message: str, hardware_id: str = '') -> DiagnosticArray:
    """One node's ``/diagnostics`` entry: OK or WARN, a message, its values as text."""
    diag = DiagnosticArray()
    diag.header.stamp = stamp
    diag.status = [DiagnosticStatus(
        level=DiagnosticStatus.WARN if warn else DiagnosticStatus.OK, name=name,
        hardware_id=hardware_id, message=message or 'ok',
        values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])]
    return diag


def stamp_ns_of(stamp: Time) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def pose_from_matrix(T: npt.NDArray[np.float64]) -> Pose:
    x, y, z, w = Rotation.from_matrix(T[:3, :3]).as_quat()
    return Pose(position=Point(x=float(T[0, 3]), y=float(T[1, 3]), z=float(T[2, 3])),
                orientation=Quaternion(x=float(x), y=float(y), z=float(z), w=float(w)))


def matrix_from_pose(pose: Pose) -> npt.NDArray[np.float64]:
    q = pose.orientation
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat([q.x, q.y, q.z, q.w]).as_matrix()
    T[:3, 3] = (pose.position.x, pose.position.y, pose.position.z)
    return T


def detection_msg(detection: Detection, index: int, frame_id: str,
                  types: MessageTypes) -> DetectedObject:
    box = detection.box
    return DetectedObject(
        header=Header(stamp=stamp_msg(detection.stamp_ns), frame_id=frame_id), index=index,
        center=Point(x=box.center_x_m, y=box.center_y_m, z=box.z_max_m / 2),
        length=box.length_m, width=box.width_m, height=box.z_max_m, heading=box.heading_rad,
        point_count=detection.point_count,
        cloud=array_to_pointcloud2(detection.points, stamp_ns=detection.stamp_ns,
                                   frame_id=frame_id, types=types))


def detection_of(msg: DetectedObject) -> Detection:
    """A detection back from its message (its cloud in any layout)."""
    stamp_ns = stamp_ns_of(msg.header.stamp)
    points, _ = to_point_frame(pointcloud2_to_array(msg.cloud), stamp_ns=stamp_ns)
    box = OrientedBox(msg.center.x, msg.center.y, msg.length, msg.width, msg.heading,
                      float(points['z'].min()) if len(points) else 0.0, msg.height)
    return Detection(stamp_ns, box, points.astype(POINT_DTYPE, copy=False))


def track_msg(snapshot: TrackSnapshot, frame_id: str) -> Track:
    box = snapshot.box
    vx, vy = snapshot.velocity_mps
    return Track(
        header=Header(stamp=stamp_msg(snapshot.stamp_ns), frame_id=frame_id),
        id=snapshot.track_id, state=int(snapshot.state),
        position=Point(x=box.center_x_m, y=box.center_y_m, z=box.z_max_m / 2),
        velocity=Vector3(x=vx, y=vy, z=0.0), length=box.length_m, width=box.width_m,
        height=box.z_max_m, heading=box.heading_rad, age_frames=snapshot.age_frames,
        hits=snapshot.hits, missed_frames=snapshot.missed_frames)


def box_of_track(msg: Track) -> OrientedBox:
    return OrientedBox(msg.position.x, msg.position.y, msg.length, msg.width, msg.heading,
                       0.0, msg.height)


def observation_msg(track: VehicleTrack, frame_id: str, types: MessageTypes,
                    ) -> VehicleObservation:
    vx, vy = track.velocity_mps
    return VehicleObservation(
        header=Header(stamp=stamp_msg(track.t_last_ns), frame_id=frame_id),
        track_id=track.track_id,
        detections=[detection_msg(d, i, frame_id, types)
                    for i, d in enumerate(track.detections)],
        velocity=Vector3(x=vx, y=vy, z=0.0), pass_time=stamp_msg(track.pass_time_ns),
        direction=track.direction, lateral_offset=track.lateral_offset_m,
        pass_speed=track.speed_at_pass_mps(),
        centres=[Point(x=float(x), y=float(y), z=0.0) for x, y in track.centres_m])


def vehicle_pass_of(msg: VehicleObservation) -> VehiclePass:
    """The pass a finished track hands over, back from its message (clouds in any layout).

    Raises:
        MessageError: If it has no detection, a direction other than +1 or -1, a non-finite
            velocity, detections not strictly oldest first, or centres that are not one
            finite point per detection (none: the velocity guesses the motion).
        PointCloudError: If a detection's cloud is malformed.

    """
    track = int(msg.track_id)
    if not msg.detections:
        raise MessageError(f'observation of track {track} has no detection')
    if int(msg.direction) not in (-1, 1):
        raise MessageError(f'observation of track {track} has direction {msg.direction!r}')
    velocity = (float(msg.velocity.x), float(msg.velocity.y))
    if not all(math.isfinite(v) for v in velocity):
        raise MessageError(f'observation of track {track} has velocity {velocity!r}')
    stamps = [stamp_ns_of(d.header.stamp) for d in msg.detections]
    if late := [k for k in range(1, len(stamps)) if stamps[k] <= stamps[k - 1]]:
        k = late[0]
        raise MessageError(f'observation of track {track} has detections out of order: '
                           f'{k} at {stamps[k]!r} ns after {k - 1} at {stamps[k - 1]!r} ns')
    centres = np.array([(c.x, c.y) for c in msg.centres], np.float64).reshape(-1, 2)
    if len(centres) not in (0, len(stamps)) or not np.isfinite(centres).all():
        raise MessageError(f'observation of track {track} has {len(centres)} centres for '
                           f'{len(stamps)} detections, or a non-finite one')
    frames = tuple(
        Frame(stamp_ns, to_point_frame(pointcloud2_to_array(d.cloud), stamp_ns=stamp_ns)[0],
              d.header.frame_id or msg.header.frame_id)
        for stamp_ns, d in zip(stamps, msg.detections, strict=True))
    return VehiclePass(track_id=track, frames=frames, velocity_mps=velocity,
                       pass_time_ns=stamp_ns_of(msg.pass_time), direction=int(msg.direction),
                       lateral_offset_m=float(msg.lateral_offset),
                       centres_m=centres if len(centres) else None)


def model_msg(model: VehicleModel, frame_id: str, types: MessageTypes, *,
              profile: LowerProfile | None) -> VehicleModelMsg:
    """A model's message: the cloud as x, y, z float32 and ``frame`` int32, vehicle frame.

    ``profile`` is the model's lower profile; None (the model had none) leaves
    ``lower_profile`` empty and its step 0.
    """
    vx, vy = model.velocity_mps
    return VehicleModelMsg(
        header=Header(stamp=stamp_msg(model.pass_time_ns), frame_id=frame_id),
        track_id=model.track_id,
        cloud=array_to_pointcloud2(model_points(model.points, model.point_frames),
                                   stamp_ns=model.pass_time_ns, frame_id=frame_id, types=types),
        frame_stamps=[stamp_msg(int(s)) for s in model.frame_stamps_ns],
        frame_poses=[pose_from_matrix(T) for T in model.frame_poses],
        frames_used=model.frames_used, frames_dropped=model.frames_dropped,
        fitness=model.fitness, rmse=model.rmse_m,
        edge_fitness=model.edge_fitness.astype(np.float64).tolist(),
        edge_rmse=model.edge_rmse.astype(np.float64).tolist(),
        length=model.length_m, width=model.width_m, height=model.height_m,
        lower_profile=[] if profile is None else profile.values.tolist(),
        lower_profile_step=0.0 if profile is None else profile.step_m,
        velocity=Vector3(x=float(vx), y=float(vy), z=0.0),
        pass_time=stamp_msg(model.pass_time_ns), direction=model.direction,
        lateral_offset=model.lateral_offset_m)


def model_of(msg: VehicleModelMsg) -> VehicleModel:
    """A model back from its message (its cloud in any layout with x, y, z and frame).

    Raises:
        PointCloudError: If the cloud is malformed or lacks one of those fields.

    """
    xyz, frames = split_model_points(pointcloud2_to_array(msg.cloud))
    poses = [matrix_from_pose(p) for p in msg.frame_poses]
    return VehicleModel(
        track_id=int(msg.track_id), points=xyz, point_frames=frames,
        frame_stamps_ns=np.array([stamp_ns_of(s) for s in msg.frame_stamps], np.int64),
        frame_poses=np.array(poses).reshape(len(poses), 4, 4),
        frames_dropped=int(msg.frames_dropped),
        edge_fitness=np.asarray(msg.edge_fitness, np.float64),
        edge_rmse=np.asarray(msg.edge_rmse, np.float64),
        length_m=float(msg.length), width_m=float(msg.width), height_m=float(msg.height),
        velocity_mps=(float(msg.velocity.x), float(msg.velocity.y)),
        pass_time_ns=stamp_ns_of(msg.pass_time), direction=int(msg.direction),
        lateral_offset_m=float(msg.lateral_offset))


def model_cloud_msg(model: VehicleModel, frame_id: str, types: MessageTypes) -> Any:
    """The merged cloud in the road frame, placed where the vehicle was in the frame nearest
    its pass time and stamped with that frame's stamp: in RViz it lies over the live points.
    """
    nearest = int(np.argmin(np.abs(model.frame_stamps_ns - model.pass_time_ns)))
    T_road_vehicle = np.linalg.inv(model.frame_poses[nearest])
    xyz = model.points @ T_road_vehicle[:3, :3].T + T_road_vehicle[:3, 3]
    return array_to_pointcloud2(model_points(xyz, model.point_frames),
                                stamp_ns=int(model.frame_stamps_ns[nearest]), frame_id=frame_id,
                                types=types)


_STATE_COLOURS = {
    TrackState.TENTATIVE: (0.6, 0.6, 0.6), TrackState.CONFIRMED: (0.1, 0.8, 0.2),
    TrackState.LOST: (1.0, 0.6, 0.0), TrackState.FINISHED: (0.2, 0.4, 1.0),
}


def track_markers(snapshots: Sequence[TrackSnapshot], frame_id: str,
                  lifetime_s: float = 0.3) -> list[Marker]:
    """A box, an id label and a velocity arrow per track, for RViz or Foxglove."""
    markers: list[Marker] = []
    lifetime = DurationMsg(sec=int(lifetime_s), nanosec=int(lifetime_s % 1 * 1e9))
    for snap in snapshots:
        box = snap.box
        header = Header(stamp=stamp_msg(snap.stamp_ns), frame_id=frame_id)
        r, g, b = _STATE_COLOURS[snap.state]
        height = max(box.z_max_m, 0.1)
        yaw = Rotation.from_euler('z', box.heading_rad).as_quat()
        centre = Pose(position=Point(x=box.center_x_m, y=box.center_y_m, z=height / 2),
                      orientation=Quaternion(x=yaw[0], y=yaw[1], z=yaw[2], w=yaw[3]))
        common = {'header': header, 'lifetime': lifetime, 'action': Marker.ADD}
        markers.append(Marker(
            ns='boxes', id=snap.track_id, type=Marker.CUBE, pose=centre,
            scale=Vector3(x=max(box.length_m, 0.1), y=max(box.width_m, 0.1), z=height),
            color=ColorRGBA(r=r, g=g, b=b, a=0.35), **common))
        speed = math.hypot(*snap.velocity_mps)
        label = Pose(position=Point(x=box.center_x_m, y=box.center_y_m, z=height + 0.6))
        markers.append(Marker(
            ns='labels', id=snap.track_id, type=Marker.TEXT_VIEW_FACING, pose=label,
            scale=Vector3(z=0.6), color=ColorRGBA(r=1.0, g=1.0, b=1.0, a=1.0),
            text=f'{snap.track_id} {speed:.1f} m/s', **common))
        vx, vy = snap.velocity_mps
        start = Point(x=box.center_x_m, y=box.center_y_m, z=height + 0.2)
        end = Point(x=box.center_x_m + vx, y=box.center_y_m + vy, z=height + 0.2)
        markers.append(Marker(
            ns='velocity', id=snap.track_id, type=Marker.ARROW, points=[start, end],
            scale=Vector3(x=0.15, y=0.3, z=0.3), color=ColorRGBA(r=r, g=g, b=b, a=1.0),
            **common))
    return markers


def classification_msg(result: VehicleClass, model: VehicleModelMsg) -> VehicleClassification:
    """A vehicle's class and axles, with the model's size, speed and pass."""
    axles = result.axles
    return VehicleClassification(
        header=model.header, track_id=model.track_id, fhwa_class=result.fhwa_class,
        class_scores=list(result.class_scores), method=result.method,
        axle_count=axles.count, axle_positions=list(axles.positions_m),
        axle_spacings=list(axles.spacings_m), dual_tires=list(axles.dual_tires),
        speed=math.hypot(model.velocity.x, model.velocity.y), direction=model.direction,
        lateral_offset=model.lateral_offset, pass_time=model.pass_time,
        length=model.length, width=model.width, height=model.height)


def class_label_marker(result: VehicleClass, model: VehicleModelMsg, frame_id: str,
                       lifetime_s: float = 10.0) -> Marker:
    """The class and axles written above the vehicle where it crossed road x = 0."""
    label = (f'{model.track_id}: class {result.fhwa_class or "?"}, {result.axles.count} axles'
             f', {model.length:.1f} m')
    return Marker(
        header=Header(stamp=model.pass_time, frame_id=frame_id), ns='class', id=model.track_id,
        type=Marker.TEXT_VIEW_FACING, action=Marker.ADD,
        pose=Pose(position=Point(x=0.0, y=float(model.lateral_offset), z=model.height + 1.2)),
        scale=Vector3(z=0.7), color=ColorRGBA(r=1.0, g=0.9, b=0.2, a=1.0), text=label,
        lifetime=DurationMsg(sec=int(lifetime_s), nanosec=int(lifetime_s % 1 * 1e9)))


def _dimension(alarm: Alarm) -> str:
    """The message's dimension names: "length", "width", "height"."""
    return alarm.dimension.removesuffix('_m')


def carriage_msg(measurement: CarriageMeasurement, rear_corner: npt.ArrayLike,
                 alarms: Sequence[Alarm], model: VehicleModelMsg,
                 frame_id: str) -> CarriageInspection:
    """A carriage as measured; ``rear_corner`` in the station frame at the pass time."""
    x, y, z = (float(v) for v in rear_corner)
    return CarriageInspection(
        header=Header(stamp=model.pass_time, frame_id=frame_id), track_id=model.track_id,
        length=measurement.length_m, width=measurement.width_m, height=measurement.height_m,
        floor_height=measurement.floor_height_m, rear_corner=Point(x=x, y=y, z=z),
        tie_bars_x=list(measurement.tie_bars_x_m), hausdorff=measurement.hausdorff_m,
        mae=measurement.mae_m, needs_review=measurement.needs_review,
        oversize=sorted({_dimension(a) for a in alarms}),
        alarms=[OversizeAlarm(dimension=_dimension(a), profile=a.profile, measured=a.measured,
                              limit=a.limit, margin=a.margin) for a in alarms])


def carriage_markers(measurement: CarriageMeasurement, rear_corner: npt.ArrayLike,
                     alarms: Sequence[Alarm], model: VehicleModelMsg, frame_id: str,
                     lifetime_s: float = 10.0) -> list[Marker]:
    """The dimensions written over the carriage's rear corner: red with each limit it is
    over, green when it is within them all."""
    x, y, z = (float(v) for v in rear_corner)
    lines = [f'{model.track_id}: {measurement.length_m:.2f} x {measurement.width_m:.2f} x '
             f'{measurement.height_m:.2f} m' + (' (review)' if measurement.needs_review else '')]
    lines += [f'OVERSIZE {_dimension(a)} {a.measured:.2f} > {a.limit:.2f} m ({a.profile})'
              for a in alarms]
    colour = ColorRGBA(r=1.0, g=0.2, b=0.2, a=1.0) if alarms else ColorRGBA(r=0.3, g=1.0,
                                                                             b=0.3, a=1.0)
    return [Marker(
        header=Header(stamp=model.pass_time, frame_id=frame_id), ns='carriage',
        id=model.track_id, type=Marker.TEXT_VIEW_FACING, action=Marker.ADD,
        pose=Pose(position=Point(x=x, y=y, z=z + 1.0)), scale=Vector3(z=0.5), color=colour,
        text='\n'.join(lines),
        lifetime=DurationMsg(sec=int(lifetime_s), nanosec=int(lifetime_s % 1 * 1e9)))]
