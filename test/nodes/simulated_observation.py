"""A simulated pass as tracking hands it over: the finished track, and its VehicleObservation
built by tracking's own conversion."""

from __future__ import annotations

import numpy as np

from lidar_fhwa.core.objects import Detection, OrientedBox
from lidar_fhwa.core.tracking import FinishReason, VehicleTrack
from lidar_fhwa.eval.model_plot import simulated_vehicle_pass
from lidar_fhwa.sim.dataset import DatasetConfig, SimulatedPass, simulate_pass


def simulated(fhwa_class: int, seed: int = 0) -> SimulatedPass:
    """Pass ``fhwa_class`` of a balanced dataset (Class 2, seed 0: a sedan at 18 m/s)."""
    return simulate_pass(DatasetConfig(), seed, fhwa_class, fhwa_class)


def simulated_track(sim: SimulatedPass, track_id: int = 1) -> VehicleTrack:
    """The track a perfect tracker would finish: boxes around each frame's points, the true
    motion."""
    vehicle_pass = simulated_vehicle_pass(sim, track_id)
    truth = sim.truth
    detections = []
    for frame in sim.frames:
        p = frame.points
        lo = np.array([p['x'].min(), p['y'].min(), p['z'].min()], np.float64)
        hi = np.array([p['x'].max(), p['y'].max(), p['z'].max()], np.float64)
        centre = (lo + hi) / 2
        box = OrientedBox(float(centre[0]), float(centre[1]), float(hi[0] - lo[0]),
                          float(hi[1] - lo[1]), 0.0, float(lo[2]), float(hi[2]))
        detections.append(Detection(frame.stamp_ns, box, p))
    stamps = np.array([f.stamp_ns for f in sim.frames], np.int64)
    speed = vehicle_pass.velocity_mps[0]
    times = (stamps - stamps[0]) * 1e-9
    centres = np.stack([truth.x_at_first_frame_m + speed * times,
                        np.full(len(stamps), truth.lateral_m)], axis=1)
    return VehicleTrack(
        track_id=track_id, detections=tuple(detections), measured_ns=stamps,
        centres_m=centres, measures_motion=np.ones(len(stamps), bool),
        velocity_mps=vehicle_pass.velocity_mps, pass_time_ns=vehicle_pass.pass_time_ns,
        pass_time_extrapolated=False, direction=truth.direction,
        lateral_offset_m=truth.lateral_m, length_m=truth.length_m, width_m=truth.width_m,
        height_m=truth.height_m, age_frames=len(stamps), finish_reason=FinishReason.LEFT_ROI)


def simulated_observation(sim: SimulatedPass, track_id: int = 1,  # noqa: ANN201 (rclpy msg)
                          cloud_frames: int = 0):
    """``sim`` as the VehicleObservation tracking would publish (the points of at most
    ``cloud_frames`` frames where it is set, as tracking's parameter of that name)."""
    from lidar_fhwa.io import rclpy_message_types
    from lidar_fhwa.nodes.convert import observation_msg

    track = simulated_track(sim, track_id)
    if cloud_frames:
        track = track.with_clouds_thinned(cloud_frames)
    return observation_msg(track, 'road', rclpy_message_types())
