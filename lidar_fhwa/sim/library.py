"""The simulator's vehicle library: randomised templates of every FHWA-CA class 1-14.

A template draws its dimensions, axle spacings and wheel sizes from realistic ranges (federal
tandem 1.02-2.44 m, 102 in wide vans, 113-125 in tractor cabs, kingpin about 4 ft behind the
trailer's nose, 1.0-1.05 m truck tyres), so the same generator state gives the same shape.
Templates are written from the front bumper (x = 0) backwards (x < 0) and then centred on their
footprint (:func:`~lidar_fhwa.sim.vehicles.centred_on_footprint`). Bodies keep the gaps that make
a lower profile informative: ground clearance, frame rails between axles, the gap between cab
and trailer, landing gear, dolly tongues.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import partial
from types import MappingProxyType
from typing import TypeVar

import numpy as np

from .errors import SimConfigError
from .mesh import Mesh, box_mesh, cylinder_mesh, merge_meshes, prism_mesh
from .vehicles import Axle, CarriageTruth, Part, VehicleShape, centred_on_footprint

GLASS_REFLECTIVITY = 0.15
CHASSIS_REFLECTIVITY = 0.25
"""Frame rails, landing gear, dollies: dark steel."""
CHROME_REFLECTIVITY = 0.85
PLATE_REFLECTIVITY = 0.9
"""Licence plates are retroreflective."""

FT_M = 0.3048
TRUCK_WHEEL_RADIUS_M = (0.5, 0.525)
"""275/80R22.5 to 11R22.5: outer diameter 1.0-1.05 m."""
TRUCK_TIRE_WIDTH_M = 0.28
STEER_TRACK_M = (2.28, 2.38)
"""Outer faces of a truck's single steer tyres."""
DUAL_TRACK_M = (2.44, 2.52)
"""Outer faces of a truck's dual tyres."""
TANDEM_SPREAD_M = (1.22, 1.52)
VAN_WIDTH_M = (2.55, 2.59)
VAN_HEIGHT_M = (3.96, 4.11)
TRAILER_FLOOR_M = (1.2, 1.3)
"""Underside of a semitrailer's floor: the top of the fifth wheel."""
KINGPIN_SETBACK_M = (1.1, 1.3)
PUP_KINGPIN_SETBACK_M = (0.75, 0.95)
PUP_LENGTH_M = (27.0 * FT_M, 28.5 * FT_M)
KPRA_MAX_M = 40.0 * FT_M
"""California: kingpin to rear axle at most 40 ft."""
UNIT_SPLIT_M = 3.0
"""Least spacing the templates keep between axle groups (well over the 2.44 m tandem limit)."""
OPEN_CARRIAGE_TEMPLATE = 'tractor_open_top_trailer'
"""The inspection station's truck: an open carriage with walls, floor, tie bars, cargo."""

_CHASSIS, _GLASS = CHASSIS_REFLECTIVITY, GLASS_REFLECTIVITY
_CHROME, _PLATE = CHROME_REFLECTIVITY, PLATE_REFLECTIVITY
_Rng = np.random.Generator
_Option = TypeVar('_Option')


@dataclass(frozen=True)
class Template:
    """One vehicle template: a recipe that draws a randomised shape of one FHWA class.

    Attributes:
        name: Template name (``'tractor_53ft_van'``), also the shape's ``template_name``.
        fhwa_class: FHWA-CA class 1..14.
        build: Draws one shape from a generator (same state, same shape).
        description: One line for people.

    """

    name: str
    fhwa_class: int
    build: Callable[[np.random.Generator], VehicleShape]
    description: str


def _u(rng: _Rng, low: float, high: float) -> float:
    return float(rng.uniform(low, high))


def _pick(rng: _Rng, options: Sequence[_Option]) -> _Option:
    return options[int(rng.integers(len(options)))]


def _paint(rng: _Rng) -> float:
    return _u(rng, 0.4, 0.8)


@dataclass
class _Builder:
    """Parts and axles of one vehicle, written from its front bumper (x = 0) backwards."""

    parts: list[Part] = field(default_factory=list)
    axles: list[Axle] = field(default_factory=list)
    carriage: CarriageTruth | None = None
    """The carriage, with ``rear_x_m`` before centring."""
    trailer_from: tuple[int, int] | None = None
    """A tractor and semitrailer's first trailer part and axle (indices as added)."""

    def add(self, name: str, mesh: Mesh, reflectivity: float) -> None:
        self.parts.append(Part(name, mesh, reflectivity))

    def box(self, name: str, x_m: tuple[float, float], z_m: tuple[float, float],
            width_m: float, reflectivity: float, y_m: float = 0.0) -> None:
        self.add(name, _box(x_m, z_m, width_m, y_m), reflectivity)

    def pair(self, name: str, x_m: tuple[float, float], z_m: tuple[float, float],
             width_m: float, y_m: float, reflectivity: float) -> None:
        """Two boxes mirrored at +-y_m, as one part."""
        self.add(name, merge_meshes([_box(x_m, z_m, width_m, s * y_m) for s in (1.0, -1.0)]),
                 reflectivity)

    def prism(self, name: str, profile_xz: Sequence[tuple[float, float]], width_m: float,
              reflectivity: float) -> None:
        self.add(name, prism_mesh(profile_xz, -width_m / 2, width_m / 2), reflectivity)

    def axle(self, x_m: float, radius_m: float, track_m: float, *, dual: bool = False,
             tire_width_m: float = TRUCK_TIRE_WIDTH_M) -> None:
        self.axles.append(Axle(x_m, radius_m, track_m, dual, tire_width_m))

    def plate(self, face_x_m: float, z_m: float, y_m: float = 0.0, width_m: float = 0.3) -> None:
        """A licence plate whose face, looking backwards, is at ``face_x_m``."""
        self.box('plate', (face_x_m - 0.01, face_x_m), (z_m, z_m + 0.15), width_m, _PLATE, y_m)

    def shape(self, name: str, fhwa_class: int) -> VehicleShape:
        axles = sorted(self.axles, key=lambda a: -a.x_m)
        parts, moved = centred_on_footprint(self.parts, axles)
        carriage = self.carriage
        if carriage is not None:
            shift = moved[0].x_m - axles[0].x_m
            carriage = replace(carriage, rear_x_m=carriage.rear_x_m + shift)
        return VehicleShape(name, fhwa_class, parts, moved, carriage)


def _box(x_m: tuple[float, float], z_m: tuple[float, float], width_m: float, y_m: float) -> Mesh:
    (x0, x1), (z0, z1) = sorted(x_m), z_m
    return box_mesh((x0, y_m - width_m / 2, z0), (x1, y_m + width_m / 2, z1))


@dataclass(frozen=True)
class _Coupling:
    """Where a semitrailer couples: the fifth wheel, and what it must stay behind [m]."""

    fifth_wheel_x: float
    tail_x: float
    """Rearmost x of what pulls it: landing gear and beams stay behind."""
    last_axle_x: float


def _group(centre_x_m: float, count: int, spread_m: float) -> list[float]:
    """x of ``count`` axles ``spread_m`` apart around ``centre_x_m``, front to rear."""
    return [centre_x_m + spread_m * ((count - 1) / 2 - i) for i in range(count)]


# --- Light vehicles ---------------------------------------------------------------------------

@dataclass(frozen=True)
class _LightSize:
    """(low, high) ranges of one light-vehicle style [m]."""

    front_overhang: tuple[float, float]
    wheelbase: tuple[float, float]
    rear_overhang: tuple[float, float]
    width: tuple[float, float]
    height: tuple[float, float]
    clearance: tuple[float, float]
    wheel_radius: tuple[float, float]
    tire_width: tuple[float, float]
    belt: tuple[float, float]
    hood: tuple[float, float]


_LIGHT = {
    'sedan': _LightSize((0.85, 1.0), (2.7, 2.95), (0.95, 1.15), (1.75, 1.88), (1.4, 1.5),
                        (0.15, 0.19), (0.31, 0.33), (0.2, 0.23), (0.85, 0.95), (1.0, 1.3)),
    'hatchback': _LightSize((0.8, 0.9), (2.5, 2.7), (0.6, 0.8), (1.7, 1.8), (1.42, 1.52),
                            (0.15, 0.18), (0.3, 0.32), (0.19, 0.21), (0.85, 0.95), (0.85, 1.05)),
    'suv': _LightSize((0.85, 1.0), (2.65, 3.0), (0.9, 1.1), (1.85, 2.0), (1.65, 1.85),
                      (0.19, 0.23), (0.35, 0.37), (0.22, 0.25), (1.0, 1.1), (1.0, 1.25)),
    'pickup': _LightSize((0.9, 1.05), (3.3, 3.7), (1.1, 1.4), (2.0, 2.1), (1.85, 2.0),
                         (0.22, 0.26), (0.38, 0.4), (0.26, 0.28), (1.1, 1.2), (1.3, 1.55)),
    'van': _LightSize((0.9, 1.0), (3.3, 4.1), (1.0, 1.3), (2.0, 2.07), (2.0, 2.7),
                      (0.18, 0.22), (0.35, 0.37), (0.22, 0.24), (1.05, 1.15), (0.7, 0.95)),
}


def _light_vehicle(b: _Builder, rng: _Rng, style: str) -> tuple[float, float]:
    """A car, SUV, pickup or van from x = 0; returns its rear x and hitch height [m]."""
    s = _LIGHT[style]
    fo, wb, ro = _u(rng, *s.front_overhang), _u(rng, *s.wheelbase), _u(rng, *s.rear_overhang)
    rear = -(fo + wb + ro)
    width, height, clear = _u(rng, *s.width), _u(rng, *s.height), _u(rng, *s.clearance)
    radius, tire = _u(rng, *s.wheel_radius), _u(rng, *s.tire_width)
    belt, hood = _u(rng, *s.belt), _u(rng, *s.hood)
    nose, paint = belt - _u(rng, 0.1, 0.2), _paint(rng)
    glass_w = width - _u(rng, 0.1, 0.2)
    top = height - 0.05
    if style == 'van':
        b.prism('body', [(0.0, clear), (0.0, nose), (-hood, belt), (rear, belt), (rear, clear)],
                width, paint)
        cab_back = -hood - _u(rng, 0.5, 0.8) - 0.6
        b.prism('windows', [(-hood, belt), (cab_back + 0.6, height), (cab_back, height),
                            (cab_back, belt)], glass_w, _GLASS)
        b.box('cargo_body', (rear, cab_back), (belt, height), width, paint)
    else:
        # The windows end ``boot`` ahead of the rear: a sedan's boot, a pickup's bed.
        windscreen = _u(rng, 0.45, 0.75)
        if style == 'sedan':
            boot, back_slope = _u(rng, 0.8, 1.1), _u(rng, 0.45, 0.65)
        elif style == 'pickup':
            room = fo + wb + ro - hood - 1.7
            boot, back_slope = fo + wb + ro - hood - _u(rng, 1.5, min(2.4, room)), 0.05
        else:
            boot, back_slope = 0.05, _u(rng, 0.1, 0.4)
        body_rear = rear + boot if style == 'pickup' else rear
        b.prism('body', [(0.0, clear), (0.0, nose), (-hood, belt), (body_rear, belt),
                         (body_rear, clear)], width, paint)
        roof = (rear + boot + back_slope, -hood - windscreen)
        b.prism('windows', [(-hood, belt), (roof[1], top), (roof[0], top), (rear + boot, belt)],
                glass_w, _GLASS)
        b.box('roof', roof, (top, height), glass_w, paint)
        if style == 'pickup':
            bed_floor, bed_top = clear + _u(rng, 0.55, 0.65), belt + _u(rng, 0.0, 0.1)
            bed = (rear, body_rear)
            b.box('bed_floor', bed, (clear + _u(rng, 0.3, 0.4), bed_floor), width, paint)
            b.pair('bed_sides', bed, (bed_floor, bed_top), 0.06, width / 2 - 0.03, paint)
            b.box('tailgate', (rear, rear + 0.06), (bed_floor, bed_top), width - 0.12, paint)
    track = width - _u(rng, 0.04, 0.1)
    for x in (-fo, -fo - wb):
        b.axle(x, radius, track, tire_width_m=tire)
    b.plate(rear, clear + _u(rng, 0.35, 0.5))
    return rear, clear + _u(rng, 0.25, 0.35)


def _light_trailer(b: _Builder, rng: _Rng, *, tow_rear_x: float, hitch_z: float, axles: int,
                   kind: str, max_width_m: float) -> None:
    """A 1- or 2-axle utility, cargo or camper trailer on the tow vehicle's hitch."""
    paint = _paint(rng)
    hitch = tow_rear_x - _u(rng, 0.1, 0.2)
    front = hitch - _u(rng, 1.0, 1.5)
    if kind == 'camper':
        length, width, floor = _u(rng, 5.5, 8.0), _u(rng, 2.3, 2.45), _u(rng, 0.55, 0.7)
    else:
        length = _u(rng, 2.4, 3.7) if axles == 1 else _u(rng, 3.7, 6.1)
        width, floor = _u(rng, 1.3, max_width_m), _u(rng, 0.45, 0.6)
    rear = front - length
    b.box('hitch', (hitch, tow_rear_x + 0.1), (hitch_z - 0.04, hitch_z + 0.04), 0.06, _CHROME)
    b.box('trailer_tongue', (front, hitch), (hitch_z - 0.05, hitch_z + 0.05), 0.12, _CHASSIS)
    radius, tire = _u(rng, 0.27, 0.36), _u(rng, 0.15, 0.22)
    for x in _group(front - length * _u(rng, 0.52, 0.6), axles, _u(rng, 0.8, 1.0)):
        b.axle(x, radius, width, tire_width_m=tire)
    if kind == 'utility':
        wall_top = floor + _u(rng, 0.3, 0.6)
        b.box('trailer_floor', (rear, front), (floor, floor + 0.08), width, paint)
        b.pair('trailer_walls', (rear, front), (floor + 0.08, wall_top), 0.04, width / 2 - 0.02,
               paint)
        b.box('trailer_front_wall', (front - 0.04, front), (floor + 0.08, wall_top), width - 0.08,
              paint)
        b.box('trailer_tailgate', (rear, rear + 0.04), (floor + 0.08, wall_top), width - 0.08,
              paint)
        if rng.random() < 0.5:
            load = length * _u(rng, 0.3, 0.8)
            x0 = front - 0.1 - _u(rng, 0.0, length - 0.2 - load)
            b.box('cargo', (x0 - load, x0), (floor + 0.08, floor + _u(rng, 0.3, 1.2)),
                  _u(rng, 0.5, width - 0.1), _u(rng, 0.3, 0.7))
    else:
        top = _u(rng, 2.9, 3.2) if kind == 'camper' else _u(rng, 1.8, 2.6)
        b.box('camper_body' if kind == 'camper' else 'trailer_box', (rear, front), (floor, top),
              width, paint)
    b.plate(rear, floor + 0.1)


def _light(b: _Builder, rng: _Rng, style: str) -> None:
    _light_vehicle(b, rng, style)


def _towing(b: _Builder, rng: _Rng, styles: tuple[str, ...], max_width_m: float) -> None:
    style = _pick(rng, styles)
    rear, hitch_z = _light_vehicle(b, rng, style)
    axles = _pick(rng, (1, 2))
    car = style in ('sedan', 'hatchback')
    kinds = ('utility', 'cargo') if car or axles == 1 else ('utility', 'cargo', 'camper')
    _light_trailer(b, rng, tow_rear_x=rear, hitch_z=hitch_z, axles=axles,
                   kind=_pick(rng, kinds), max_width_m=max_width_m)


def _motorcycle(b: _Builder, rng: _Rng) -> None:
    """A motorcycle with its rider: two single centred wheels."""
    radius, tire, wheelbase = _u(rng, 0.3, 0.34), _u(rng, 0.12, 0.19), _u(rng, 1.4, 1.65)
    front = -(radius + _u(rng, 0.05, 0.15))
    rear = front - wheelbase
    paint, clear = _paint(rng), _u(rng, 0.13, 0.17)
    b.box('frame', (rear + 0.25, front - 0.25), (clear, 0.6), 0.35, paint)
    b.box('tank', (front - 0.8, front - 0.35), (0.6, 0.95), 0.32, paint)
    b.box('seat', (rear + 0.05, front - 0.8), (0.6, 0.8), 0.3, _u(rng, 0.2, 0.4))
    b.prism('fork', [(front + 0.03, radius), (front - 0.05, radius), (front - 0.3, 1.0),
                     (front - 0.22, 1.0)], 0.22, _CHROME)
    b.box('handlebar', (front - 0.33, front - 0.25), (0.98, 1.05), _u(rng, 0.7, 0.85), _CHROME)
    b.box('headlight', (front - 0.25, front - 0.05), (0.8, 1.0), 0.3, paint)
    top = 2 * radius
    b.box('front_fender', (front - 0.6 * radius, front + radius + 0.05), (top + 0.02, top + 0.06),
          tire + 0.04, paint)
    tail = rear - radius - _u(rng, 0.05, 0.2)
    b.box('rear_fender', (tail, rear + 0.4 * radius), (top + 0.03, top + 0.08), tire + 0.06,
          paint)
    b.plate(tail, top - 0.12, width_m=0.18)
    b.add('exhaust', cylinder_mesh((rear + 0.1, -0.2, 0.35), 0.05, 0.7, axis=0, segments=8),
          _CHROME)
    hip = front - 0.95 - _u(rng, 0.0, 0.15)
    clothes = _u(rng, 0.2, 0.6)
    b.pair('rider_legs', (hip + 0.05, front - 0.5), (0.35, 0.8), 0.12, 0.2, clothes)
    b.prism('rider_torso', [(hip - 0.15, 0.8), (hip + 0.15, 0.8), (hip + 0.35, 1.45),
                            (hip + 0.05, 1.45)], 0.42, clothes)
    b.box('helmet', (hip + 0.07, hip + 0.33), (1.45, 1.45 + _u(rng, 0.24, 0.28)), 0.27,
          _paint(rng))
    for x in (front, rear):
        b.axle(x, radius, tire, tire_width_m=tire)


# --- Buses ------------------------------------------------------------------------------------

def _side_windows(b: _Builder, x_m: tuple[float, float], z_m: tuple[float, float],
                  width_m: float) -> None:
    b.pair('side_windows', x_m, z_m, 0.01, width_m / 2 + 0.005, _GLASS)


def _transit_bus(b: _Builder, rng: _Rng) -> None:
    """A 40 ft low-floor transit bus: two axles, dual rear tyres."""
    length, width, height = _u(rng, 11.9, 12.3), _u(rng, 2.53, 2.57), _u(rng, 3.0, 3.3)
    clear, fo, wb = _u(rng, 0.25, 0.32), _u(rng, 2.1, 2.4), _u(rng, 5.9, 7.2)
    paint, roof = _paint(rng), height - _u(rng, 0.2, 0.3)
    b.box('body', (-length, -0.02), (clear, roof), width, paint)
    b.box('windscreen', (-0.02, 0.0), (0.9, roof - 0.1), width - 0.1, _GLASS)
    _side_windows(b, (-length + 1.0, -1.2), (1.1, roof - 0.2), width)
    b.box('roof_equipment', (-0.6 * length, -0.25 * length), (roof, height), 0.7 * width, paint)
    radius = _u(rng, 0.5, 0.52)
    b.axle(-fo, radius, _u(rng, 2.3, 2.4))
    b.axle(-fo - wb, radius, _u(rng, 2.4, 2.5), dual=True)
    b.plate(-length, 0.6)


def _school_bus(b: _Builder, rng: _Rng) -> None:
    """A conventional (type C) school bus: hood, long body, two axles, dual rear tyres."""
    length, width, height = _u(rng, 10.0, 12.2), _u(rng, 2.38, 2.44), _u(rng, 3.0, 3.2)
    hood, fo, clear = _u(rng, 1.2, 1.5), _u(rng, 0.9, 1.2), _u(rng, 0.3, 0.4)
    wb = _u(rng, 5.3, min(7.0, length - fo - 2.2))
    paint = _u(rng, 0.6, 0.8)
    b.box('bumper', (-0.25, 0.0), (0.35, 0.65), width - 0.1, _CHROME)
    hood_top = _u(rng, 1.4, 1.6)
    b.prism('hood', [(-0.2, 0.55), (-0.2, hood_top - 0.2), (-hood, hood_top), (-hood, 0.55)],
            0.85 * width, paint)
    b.box('body', (-length, -hood), (clear, height), width, paint)
    b.box('windscreen', (-hood, -hood + 0.02), (1.6, height - 0.3), width - 0.2, _GLASS)
    _side_windows(b, (-length + 0.8, -hood - 0.6), (1.5, height - 0.35), width)
    radius = _u(rng, 0.48, 0.52)
    b.axle(-fo, radius, _u(rng, 2.2, 2.3))
    b.axle(-fo - wb, radius, _u(rng, 2.3, 2.4), dual=True)
    b.plate(-length, 0.7)


def _coach_bus(b: _Builder, rng: _Rng) -> None:
    """A 45 ft motorcoach: steer axle, dual drive axle and a single-tyre tag axle."""
    length, width, height = _u(rng, 13.6, 13.75), _u(rng, 2.53, 2.57), _u(rng, 3.5, 3.7)
    clear, fo, ro = _u(rng, 0.3, 0.36), _u(rng, 2.0, 2.3), _u(rng, 2.3, 2.9)
    spread, paint = _u(rng, 1.35, 1.55), _paint(rng)
    b.prism('body', [(-0.02, clear), (-0.02, height - 0.4), (-0.35, height), (-length, height),
                     (-length, clear)], width, paint)
    b.box('windscreen', (-0.02, 0.0), (1.3, height - 0.5), width - 0.1, _GLASS)
    _side_windows(b, (-length + 1.5, -1.0), (2.0, height - 0.3), width)
    radius = _u(rng, 0.5, 0.52)
    b.axle(-fo, radius, _u(rng, 2.3, 2.4))
    b.axle(-length + ro + spread, radius, _u(rng, 2.4, 2.5), dual=True)
    b.axle(-length + ro, radius, _u(rng, 2.3, 2.4))
    b.plate(-length, 0.7)


# --- Truck pieces -----------------------------------------------------------------------------

def _cab(b: _Builder, rng: _Rng, *, bbc_m: float, hood_m: float, width_m: float,
         roof_m: float, paint: float) -> tuple[float, float]:
    """Bumper, hood (a cab-over has ``hood_m = 0``) and a day cab ending ``bbc_m`` behind the
    bumper; returns the cab's underside and the x where its roof starts [m]."""
    b.box('bumper', (-0.3, 0.0), (0.35, 0.7), width_m - 0.1, _CHROME)
    if hood_m > 0:
        hood_top = _u(rng, 1.45, 1.7)
        b.prism('hood', [(-0.25, 0.6), (-0.25, hood_top - 0.2), (-hood_m, hood_top),
                         (-hood_m, 0.6)], 0.88 * width_m, paint)
        front, bottom, belt = -hood_m, _u(rng, 0.95, 1.1), hood_top + 0.1
        slope = _u(rng, 0.25, 0.4)
    else:
        front, bottom, belt = -0.2, _u(rng, 0.65, 0.8), _u(rng, 1.5, 1.75)
        slope = _u(rng, 0.05, 0.15)
    b.box('cab', (-bbc_m, front), (bottom, belt), width_m, paint)
    b.prism('cab_windows', [(front, belt), (front - slope, roof_m - 0.1), (-bbc_m, roof_m - 0.1),
                            (-bbc_m, belt)], width_m - 0.06, _GLASS)
    b.box('cab_roof', (-bbc_m, front - slope), (roof_m - 0.1, roof_m), width_m - 0.06, paint)
    return bottom, front - slope


def _mud_flaps(b: _Builder, x_m: float, track_m: float) -> None:
    b.pair('mud_flaps', (x_m - 0.02, x_m), (0.25, 0.9), 0.6, track_m / 2 - 0.3, _CHASSIS)


def _rear_guard(b: _Builder, rng: _Rng, *, rear_x: float, top_m: float, width_m: float) -> None:
    """A rear underride guard (bottom under 22 in) on two posts, with the plate."""
    x = (rear_x + 0.05, rear_x + 0.2)
    b.box('underride_guard', x, (_u(rng, 0.4, 0.48), 0.56), width_m - 0.2, _CHASSIS)
    b.pair('underride_posts', x, (0.56, top_m), 0.1, 0.7, _CHASSIS)
    b.plate(rear_x + 0.05, 0.6, y_m=-0.45)


def _landing_gear(b: _Builder, rng: _Rng, x_m: float, top_m: float) -> None:
    foot = _u(rng, 0.2, 0.35)
    b.add('landing_gear', merge_meshes(
        [_box((x_m - 0.06, x_m + 0.06), (foot, top_m), 0.12, s * 0.6) for s in (1.0, -1.0)]
        + [_box((x_m - 0.13, x_m + 0.13), (foot, foot + 0.05), 0.26, s * 0.6)
           for s in (1.0, -1.0)]), _CHASSIS)


def _open_carriage(b: _Builder, rng: _Rng, *, front_x: float, length_m: float, width_m: float,
                   floor_m: float, top_m: float, tie_bars: int, truth: bool,
                   paint: float) -> None:
    """An open carriage: floor, walls, tie bars across the top and perhaps a heap of cargo.

    With ``truth`` its parts are named ``carriage_*`` and ``b.carriage`` is filled.
    """
    name = 'carriage' if truth else 'body'
    rear, wall = front_x - length_m, _u(rng, 0.04, 0.08)
    floor_top = floor_m + _u(rng, 0.08, 0.15)
    b.box(f'{name}_floor', (rear, front_x), (floor_m, floor_top), width_m, paint)
    b.pair(f'{name}_side_walls', (rear, front_x), (floor_top, top_m), wall,
           width_m / 2 - wall / 2, paint)
    inner = width_m - 2 * wall
    b.box(f'{name}_front_wall', (front_x - wall, front_x), (floor_top, top_m), inner, paint)
    b.box(f'{name}_tailgate', (rear, rear + wall), (floor_top, top_m), inner, paint)
    bar = _u(rng, 0.05, 0.08)
    pitch = (length_m - 2 * wall) / (tie_bars + 1)
    bars_x = sorted(wall + pitch * (i + 1 + _u(rng, -0.2, 0.2)) for i in range(tie_bars))
    if bars_x:
        b.add(f'{name}_tie_bars', merge_meshes(
            [_box((rear + d - bar / 2, rear + d + bar / 2), (top_m - bar, top_m), width_m, 0.0)
             for d in bars_x]), paint)
    if rng.random() < 0.6:
        x0, x1 = rear + wall + 0.02, front_x - wall - 0.02
        fill = floor_top + _u(rng, 0.25, 0.85) * (top_m - bar - 0.1 - floor_top)
        slope = _u(rng, 0.1, 0.25) * (x1 - x0)
        b.prism('cargo', [(x1, floor_top), (x1 - slope, fill), (x0 + slope, fill), (x0, floor_top)],
                inner - 0.04, _u(rng, 0.3, 0.7))
    if truth:
        b.carriage = CarriageTruth(length_m, width_m, top_m, floor_m, rear, tuple(bars_x))


def _fuel_tanks(b: _Builder, rng: _Rng, *, x_m: tuple[float, float], width_m: float,
                sides: tuple[float, ...]) -> None:
    """Cylindrical fuel tanks under the cab, within the x range (front, rear) if they fit."""
    front, rear = x_m
    length = min(_u(rng, 0.9, 1.6), front - rear)
    radius, z = _u(rng, 0.28, 0.35), _u(rng, 0.65, 0.8)
    if length > 0.5:
        y = width_m / 2 - radius - 0.02
        b.add('fuel_tanks', merge_meshes(
            [cylinder_mesh((front - length / 2, s * y, z), radius, length, axis=0, segments=12)
             for s in sides]), _CHROME)


def _tractor(b: _Builder, rng: _Rng, *, sleeper: bool, drive_axles: int, setback_m: float,
             floor_m: float, nose_room_m: float = 0.0) -> _Coupling:
    """A conventional tractor from x = 0, and where its semitrailer couples.

    The fifth wheel sits so the trailer's nose (``setback_m`` ahead of the kingpin) clears
    the cab by 0.8-1.3 m plus ``nose_room_m`` (a reefer unit), or further back where the
    drive axles must keep ``UNIT_SPLIT_M`` from the steer axle.
    """
    paint, width = _paint(rng), _u(rng, 2.44, 2.52)
    bbc, roof = _u(rng, 2.87, 3.18), _u(rng, 2.9, 3.15)
    bottom, roof_front = _cab(b, rng, bbc_m=bbc, hood_m=_u(rng, 1.6, 1.9), width_m=width,
                              roof_m=roof, paint=paint)
    back, fairing_top = -bbc, None
    if sleeper:
        back -= _u(rng, 1.22, 1.83)
        fairing_top = _u(rng, 3.5, 4.0)
        b.box('sleeper', (back, -bbc + 0.05), (bottom, fairing_top), width, paint)
    elif rng.random() < 0.4:
        fairing_top = _u(rng, 3.4, 3.9)
    if fairing_top is not None:
        b.prism('roof_fairing', [(roof_front, roof), (-bbc + 0.3, fairing_top),
                                 (-bbc, fairing_top), (-bbc, roof)], width - 0.1, paint)
    gap = _u(rng, 0.8, 1.3) + nose_room_m + (0.5 if drive_axles == 3 else 0.0)
    radius, spread = _u(rng, *TRUCK_WHEEL_RADIUS_M), _u(rng, *TANDEM_SPREAD_M)
    steer, ahead = -_u(rng, 0.95, 1.3), _u(rng, 0.1, 0.3)
    centre = min(back - gap - setback_m - ahead,
                 steer - UNIT_SPLIT_M - spread * (drive_axles - 1) / 2)
    fifth, drives = centre + ahead, _group(centre, drive_axles, spread)
    b.axle(steer, radius, _u(rng, *STEER_TRACK_M))
    track = _u(rng, *DUAL_TRACK_M)
    for x in drives:
        b.axle(x, radius, track, dual=True)
    frame_top = floor_m - _u(rng, 0.14, 0.2)
    frame_end = drives[-1] - _u(rng, 0.55, 0.85)
    b.pair('frame_rails', (-0.3, frame_end), (frame_top - 0.28, frame_top), 0.1, 0.43, _CHASSIS)
    b.box('fifth_wheel', (fifth - 0.45, fifth + 0.45), (frame_top, floor_m), 0.95, _CHASSIS)
    _fuel_tanks(b, rng, x_m=(steer - radius - 0.3, drives[0] + radius + 0.15), width_m=width,
                sides=(1.0, -1.0))
    flap_x = drives[-1] - radius - 0.15
    _mud_flaps(b, flap_x, track)
    return _Coupling(fifth, min(frame_end, flap_x - 0.02), drives[-1])


def _semitrailer(b: _Builder, rng: _Rng, kind: str, *, coupling: _Coupling, length_m: float,
                 setback_m: float, floor_m: float, axle_count: int, truth: bool = False,
                 container_m: float = 0.0) -> float:
    """A semitrailer whose kingpin rests on the fifth wheel; returns its rear x [m].

    Its axles sit 0.9-1.5 m from the rear (more where the kingpin-to-rear-axle limit needs),
    at least ``UNIT_SPLIT_M`` behind the last axle pulling it; landing gear and beams stay
    behind the coupling's tail. Kinds: van, reefer, flatbed, tanker, container, open_top.
    """
    paint, width = _paint(rng), _u(rng, *VAN_WIDTH_M)
    nose_x, tail_x = coupling.fifth_wheel_x + setback_m, coupling.tail_x
    kingpin, rear = coupling.fifth_wheel_x, nose_x - length_m
    radius, spread = _u(rng, *TRUCK_WHEEL_RADIUS_M), _u(rng, *TANDEM_SPREAD_M)
    overhang = max(0.9, length_m - setback_m - KPRA_MAX_M)
    overhang = min(_u(rng, overhang, overhang + 0.6),
                   coupling.last_axle_x - UNIT_SPLIT_M - spread * (axle_count - 1) - rear)
    axles = _group(rear + overhang + spread * (axle_count - 1) / 2, axle_count, spread)
    track = _u(rng, *DUAL_TRACK_M)
    for x in axles:
        b.axle(x, radius, track, dual=True)
    b.pair('slider', (axles[0] + 0.6, axles[-1] - 0.6), (floor_m - 0.3, floor_m), 0.1, 0.5,
           _CHASSIS)
    landing = min(kingpin - _u(rng, 1.6, 2.4), tail_x - _u(rng, 0.3, 0.6))
    beam_front, gear_top = min(kingpin - 0.6, tail_x - 0.3), floor_m
    _rear_guard(b, rng, rear_x=rear, top_m=floor_m, width_m=width)
    if kind in ('van', 'reefer'):
        top = _u(rng, *VAN_HEIGHT_M)
        b.box('carriage_box' if truth else 'van_box', (rear, nose_x), (floor_m, top), width, paint)
        if kind == 'reefer':
            b.box('reefer_unit', (nose_x, nose_x + _u(rng, 0.35, 0.5)),
                  (top - _u(rng, 1.0, 1.3), top - _u(rng, 0.05, 0.15)), _u(rng, 1.8, 2.0),
                  _u(rng, 0.5, 0.8))
        skirt = (axles[0] + radius + 0.3, landing - 0.3)
        if rng.random() < 0.3 and skirt[1] - skirt[0] > 1.0:
            b.pair('side_skirts', skirt, (_u(rng, 0.3, 0.4), floor_m), 0.02, width / 2 - 0.01,
                   paint)
        if truth:
            b.carriage = CarriageTruth(length_m, width, top, floor_m, rear)
    elif kind == 'flatbed':
        deck = floor_m + 0.15
        b.box('deck', (rear, nose_x), (floor_m, deck), width, paint)
        b.pair('main_beams', (rear + 0.3, beam_front), (floor_m - _u(rng, 0.3, 0.45), floor_m),
               0.12, 0.45, _CHASSIS)
        if rng.random() < 0.7:
            b.box('headboard', (nose_x - 0.12, nose_x), (deck, deck + _u(rng, 1.0, 1.5)),
                  width - 0.1, paint)
        if rng.random() < 0.7:
            _deck_cargo(b, rng, front_x=nose_x - 0.3, rear_x=rear + 0.2, deck_m=deck,
                        width_m=width)
    elif kind == 'tanker':
        tank_r = _u(rng, 0.95, 1.05)
        b.add('tank', cylinder_mesh((nose_x - (length_m - 0.2) / 2, 0.0, floor_m + tank_r),
                                    tank_r, length_m - 0.2, axis=0, segments=16),
              _u(rng, 0.6, 0.85))
        b.box('subframe', (axles[0] + 0.8, axles[-1] - 0.8), (floor_m - 0.3, floor_m + 0.3), 1.2,
              _CHASSIS)
        gear_top = floor_m + 0.25  # up to the round tank
    elif kind == 'container':
        plate_top = floor_m + 0.1
        b.box('gooseneck', (beam_front, nose_x), (floor_m, plate_top), 1.0, _CHASSIS)
        b.pair('chassis_beams', (rear, beam_front), (floor_m - 0.25, plate_top), 0.12, 0.45,
               _CHASSIS)
        b.add('bolsters', merge_meshes(
            [_box((x - 0.08, x + 0.08), (floor_m - 0.05, plate_top), 2.44, 0.0)
             for x in (nose_x - 0.1, (nose_x + rear) / 2, rear + 0.1)]), _CHASSIS)
        height = 2.896 if rng.random() < 0.5 else 2.591
        b.box('container', (rear + 0.05, rear + 0.05 + container_m),
              (plate_top, plate_top + height), 2.438, paint)
    elif kind == 'open_top':
        b.pair('main_beams', (rear + 0.3, beam_front), (floor_m - 0.35, floor_m), 0.12, 0.45,
               _CHASSIS)
        _open_carriage(b, rng, front_x=nose_x, length_m=length_m, width_m=width,
                       floor_m=floor_m, top_m=_u(rng, 3.0, 3.8),
                       tie_bars=int(rng.integers(2, 6)), truth=truth, paint=paint)
    else:
        msg = f'Unknown semitrailer kind {kind!r}'
        raise SimConfigError(msg)
    _landing_gear(b, rng, landing, gear_top)
    return rear


def _deck_cargo(b: _Builder, rng: _Rng, *, front_x: float, rear_x: float, deck_m: float,
                width_m: float) -> None:
    """One to three loads (crates, lumber, steel) on a flat deck."""
    pieces = int(rng.integers(1, 4))
    seg = (front_x - rear_x) / pieces
    for i in range(pieces):
        length = seg * _u(rng, 0.5, 0.9)
        x1 = front_x - i * seg - _u(rng, 0.0, seg - length)
        height = _u(rng, 0.4, min(2.4, 4.1 - deck_m))
        b.box('cargo', (x1 - length, x1), (deck_m, deck_m + height), _u(rng, 1.6, width_m - 0.05),
              _u(rng, 0.3, 0.7))


def _dolly(b: _Builder, rng: _Rng, *, lead_rear_x: float, floor_m: float) -> _Coupling:
    """A converter dolly on the lead trailer's pintle, and where the pup couples."""
    pintle = lead_rear_x - 0.25
    b.box('pintle_hook', (pintle, lead_rear_x + 0.3), (0.7, floor_m), 0.25, _CHASSIS)
    axle = pintle - _u(rng, 1.8, 2.1)
    b.box('dolly_tongue', (pintle, axle + 0.5), (0.7, 0.82), 0.14, _CHASSIS)
    b.box('dolly_frame', (axle - 0.6, axle + 0.6), (0.75, 0.95), 1.0, _CHASSIS)
    fifth = axle + _u(rng, 0.0, 0.1)
    b.box('dolly_fifth_wheel', (fifth - 0.4, fifth + 0.4), (0.95, floor_m), 0.9, _CHASSIS)
    b.axle(axle, _u(rng, *TRUCK_WHEEL_RADIUS_M), _u(rng, *DUAL_TRACK_M), dual=True)
    return _Coupling(fifth, axle - 0.6, axle)


def _straight_truck(b: _Builder, rng: _Rng, *, body: str, rear_axles: str, heavy: bool = True,
                    wheelbase_m: tuple[float, float] = (0.0, 0.0),
                    body_length_m: tuple[float, float] = (0.0, 0.0), truth: bool = True,
                    guard: bool = True) -> float:
    """A single-unit truck from x = 0; returns its rear x [m].

    Bodies: box, dump, mixer. Rear axles: single, tandem, pusher_tandem (a single-tyre lift
    axle ahead of the tandem) or twin_steer_tandem. A heavy truck puts its rear group
    ``wheelbase_m`` behind the steer axle (to the group's centre) and ends its body behind
    it; a medium box truck draws its box length and puts the axle 20-30 % of it from the rear.
    """
    paint, width = _paint(rng), _u(rng, 2.4, 2.5)
    cab_over = not heavy and rng.random() < 0.4
    if heavy:
        bbc, hood, roof = _u(rng, 2.6, 3.05), _u(rng, 1.5, 1.8), _u(rng, 2.75, 3.05)
    elif cab_over:
        bbc, hood, roof = _u(rng, 1.8, 2.2), 0.0, _u(rng, 2.5, 2.9)
    else:
        bbc, hood, roof = _u(rng, 2.2, 2.6), _u(rng, 1.1, 1.4), _u(rng, 2.5, 2.9)
    _cab(b, rng, bbc_m=bbc, hood_m=hood, width_m=width, roof_m=roof, paint=paint)
    radius = _u(rng, *TRUCK_WHEEL_RADIUS_M) if heavy else _u(rng, 0.41, 0.5)
    steer = -_u(rng, 0.95, 1.3)
    steer_track = _u(rng, *STEER_TRACK_M) if heavy else _u(rng, 2.0, 2.2)
    b.axle(steer, radius, steer_track)
    if rear_axles == 'twin_steer_tandem':
        b.axle(steer - _u(rng, 1.5, 1.9), radius, steer_track)
    frame_top = _u(rng, 0.95, 1.08) if heavy else _u(rng, 0.8, 0.95)
    front, body_w = -bbc - _u(rng, 0.1, 0.3), _u(rng, 2.4, 2.55)
    count, spread = 1 if rear_axles == 'single' else 2, _u(rng, *TANDEM_SPREAD_M)
    if heavy:
        drives = _group(steer - _u(rng, *wheelbase_m), count, spread)
        rear = drives[-1] - (_u(rng, 0.9, 1.4) if body == 'dump' else _u(rng, 1.0, 2.0))
    else:
        length = _u(rng, *body_length_m)
        rear = front - length
        drives = _group(rear + 0.3 + length * _u(rng, 0.2, 0.3), count, spread)
    floor = frame_top
    if body == 'mixer':
        rear = min(_mixer(b, rng, front_x=front, frame_top_m=frame_top, paint=paint),
                   drives[-1] - radius - 0.3)
    elif body == 'box':
        floor, top = frame_top + _u(rng, 0.12, 0.2), _u(rng, 3.2, 3.8)
        b.box('carriage_box' if truth else 'van_box', (rear, front), (floor, top), body_w, paint)
        if truth:
            b.carriage = CarriageTruth(front - rear, body_w, top, floor, rear)
    elif body == 'dump':
        floor = frame_top + _u(rng, 0.2, 0.35)
        top = max(floor + _u(rng, 1.2, 1.7), roof + 0.15)
        b.pair('subframe', (rear, front), (frame_top, floor), 0.12, 0.43, _CHASSIS)
        b.box('hoist', (front - 0.9, front - 0.3), (frame_top, floor), 0.5, _CHASSIS)
        b.box('cab_protector', (front, front + _u(rng, 0.4, 0.7)), (top - 0.08, top), body_w,
              paint)
        _open_carriage(b, rng, front_x=front, length_m=front - rear, width_m=body_w,
                       floor_m=floor, top_m=top, tie_bars=0, truth=truth, paint=paint)
    else:
        msg = f'Unknown truck body {body!r}'
        raise SimConfigError(msg)
    track = _u(rng, *DUAL_TRACK_M) if heavy else _u(rng, 2.25, 2.4)
    for x in drives:
        b.axle(x, radius, track, dual=True)
    if rear_axles == 'pusher_tandem':
        b.axle(drives[0] + _u(rng, 1.3, 1.6), radius, steer_track)
    b.pair('frame_rails', (-0.3, rear), (frame_top - 0.25, frame_top), 0.1, 0.43, _CHASSIS)
    if heavy:
        first = max(x for x in (a.x_m for a in b.axles) if x < steer - 0.1)
        _fuel_tanks(b, rng, x_m=(steer - radius - 0.3, first + radius + 0.15), width_m=width,
                    sides=(1.0,))
    _mud_flaps(b, drives[-1] - radius - 0.15, track)
    if guard:
        _rear_guard(b, rng, rear_x=rear, top_m=floor, width_m=body_w)
    return rear


def _truck(b: _Builder, rng: _Rng, *, body: str, rear_axles: tuple[str, ...],
           heavy: bool = True, wheelbase_m: tuple[float, float] = (0.0, 0.0),
           body_length_m: tuple[float, float] = (0.0, 0.0)) -> None:
    """A single-unit truck, its rear axles picked from ``rear_axles``."""
    _straight_truck(b, rng, body=body, rear_axles=_pick(rng, rear_axles), heavy=heavy,
                    wheelbase_m=wheelbase_m, body_length_m=body_length_m)


def _mixer(b: _Builder, rng: _Rng, *, front_x: float, frame_top_m: float,
           paint: float) -> float:
    """A tilted mixer drum with pedestals, hopper and chute; returns its rear x [m]."""
    length, radius = _u(rng, 3.8, 4.2), _u(rng, 0.95, 1.05)
    tilt = math.radians(_u(rng, 9.0, 12.0))
    c, s = math.cos(tilt), math.sin(tilt)
    half_x, half_z = length / 2 * c + radius * s, length / 2 * s + radius * c
    xc, zc = front_x - 0.2 - half_x, frame_top_m + 0.1 + half_z
    rotation = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])  # the rear end rises
    b.add('drum', cylinder_mesh((0.0, 0.0, 0.0), radius, length, axis=0, segments=16)
          .transformed(rotation, (xc, 0.0, zc)), paint)
    drum_rear = xc - half_x
    mouth_z = zc + length / 2 * s
    b.box('drum_pedestals', (front_x - 0.5, front_x - 0.2), (frame_top_m, frame_top_m + 0.9),
          1.0, _CHASSIS)
    b.box('rear_pedestal', (drum_rear + 0.4, drum_rear + 0.8), (frame_top_m, mouth_z - 0.3), 1.2,
          _CHASSIS)
    b.box('hopper', (drum_rear - 0.3, drum_rear + 0.2), (mouth_z - 0.2, mouth_z + 0.6), 0.8,
          paint)
    x0, z0 = drum_rear - 0.2, mouth_z - 0.3
    b.prism('chute', [(x0, z0), (x0, z0 - 0.12), (x0 - 0.8, z0 - 0.62), (x0 - 0.8, z0 - 0.5)],
            0.45, _CHASSIS)
    return min(drum_rear - _u(rng, 0.3, 0.6), x0 - 0.8)


# --- Combinations -----------------------------------------------------------------------------

def _semi(b: _Builder, rng: _Rng, *, kinds: tuple[str, ...], lengths_ft: tuple[float, ...] = (),
          length_m: tuple[float, float] = (0.0, 0.0), trailer_axles: int = 2,
          drive_axles: int = 2, truth: bool = False) -> None:
    """A tractor pulling one semitrailer of one of ``kinds``, its length picked from
    ``lengths_ft`` or drawn from the range ``length_m``."""
    kind = _pick(rng, kinds)
    length = _pick(rng, lengths_ft) * FT_M if lengths_ft else _u(rng, *length_m)
    container = 0.0
    if kind == 'container':
        container = _pick(rng, (6.058, 12.192, 13.716))
        length = container + (_u(rng, 1.6, 2.0) if container < 7 else _u(rng, 0.1, 0.3))
    floor = _u(rng, 1.12, 1.2) if kind == 'container' else _u(rng, *TRAILER_FLOOR_M)
    short = length < 10.0
    setback = _u(rng, *(PUP_KINGPIN_SETBACK_M if short else KINGPIN_SETBACK_M))
    sleeper = not short and bool(rng.random() < 0.5)
    coupling = _tractor(b, rng, sleeper=sleeper, drive_axles=drive_axles, setback_m=setback,
                        floor_m=floor, nose_room_m=0.5 if kind == 'reefer' else 0.0)
    b.trailer_from = (len(b.parts), len(b.axles))
    _semitrailer(b, rng, kind, coupling=coupling, length_m=length, setback_m=setback,
                 floor_m=floor, axle_count=trailer_axles, truth=truth, container_m=container)


def _multi_trailer(b: _Builder, rng: _Rng, *, drive_axles: int | None, trailers: int,
                   lead_ft: float = 0.0) -> None:
    """Doubles and triples: a tractor, a lead semitrailer, then dollies with pups."""
    drives = drive_axles if drive_axles is not None else _pick(rng, (1, 2))
    floor = _u(rng, *TRAILER_FLOOR_M)
    setback = _u(rng, *(KINGPIN_SETBACK_M if lead_ft else PUP_KINGPIN_SETBACK_M))
    coupling = _tractor(b, rng, sleeper=bool(lead_ft) and bool(rng.random() < 0.5),
                        drive_axles=drives, setback_m=setback, floor_m=floor)
    length = lead_ft * FT_M if lead_ft else _u(rng, *PUP_LENGTH_M)
    rear = _semitrailer(b, rng, 'van', coupling=coupling, length_m=length, setback_m=setback,
                        floor_m=floor, axle_count=2 if lead_ft else 1)
    for _ in range(trailers - 1):
        coupling = _dolly(b, rng, lead_rear_x=rear, floor_m=floor)
        setback = _u(rng, *PUP_KINGPIN_SETBACK_M)
        rear = _semitrailer(b, rng, 'van', coupling=coupling, length_m=_u(rng, *PUP_LENGTH_M),
                            setback_m=setback, floor_m=floor, axle_count=1)


def _truck_full_trailer(b: _Builder, rng: _Rng) -> None:
    """A tandem straight truck pulling a full trailer on two single axles far apart."""
    body = _pick(rng, ('dump', 'box'))
    truck_rear = _straight_truck(b, rng, body=body, rear_axles='tandem', wheelbase_m=(4.8, 5.6),
                                 truth=False, guard=False)
    paint = _paint(rng)
    hitch = truck_rear - 0.2
    b.box('pintle_hook', (hitch, truck_rear + 0.3), (0.7, 0.95), 0.25, _CHASSIS)
    front_axle = hitch - _u(rng, 2.0, 3.0)
    b.box('drawbar', (hitch, front_axle + 0.6), (0.7, 0.85), 0.14, _CHASSIS)
    front = front_axle + _u(rng, 0.6, 1.1)
    length, width, floor = _u(rng, 5.8, 7.6), _u(rng, 2.4, 2.55), _u(rng, 1.2, 1.35)
    rear = front - length
    radius, track = _u(rng, *TRUCK_WHEEL_RADIUS_M), _u(rng, *DUAL_TRACK_M)
    for x in (front_axle, rear + _u(rng, 0.8, 1.4)):
        b.axle(x, radius, track, dual=True)
    b.box('turntable', (front_axle - 0.6, front_axle + 0.6), (0.9, floor), 1.2, _CHASSIS)
    b.pair('trailer_frame', (rear, front), (floor - 0.25, floor), 0.12, 0.45, _CHASSIS)
    if body == 'dump':
        _open_carriage(b, rng, front_x=front, length_m=length, width_m=width, floor_m=floor,
                       top_m=floor + _u(rng, 1.2, 1.7), tie_bars=0, truth=False, paint=paint)
    else:
        b.box('van_box', (rear, front), (floor, _u(rng, 3.6, 4.1)), width, paint)
    _rear_guard(b, rng, rear_x=rear, top_m=floor, width_m=width)


# --- The templates ----------------------------------------------------------------------------

_BODIES: dict[str, Callable[[_Builder, _Rng], None]] = {}
"""Each template's recipe, for the draws that need more than its shape."""


def _template(name: str, fhwa_class: int, description: str,
              body: Callable[[_Builder, _Rng], None]) -> Template:
    _BODIES[name] = body

    def build(rng: _Rng) -> VehicleShape:
        b = _Builder()
        body(b, rng)
        return b.shape(name, fhwa_class)
    return Template(name, fhwa_class, build, description)


_T = _template
TEMPLATES: Mapping[str, Template] = MappingProxyType({t.name: t for t in (
    _T('motorcycle', 1, 'Motorcycle with its rider', _motorcycle),
    _T('sedan', 2, 'Sedan, 4.5-5.1 m', partial(_light, style='sedan')),
    _T('hatchback', 2, 'Hatchback, 3.9-4.4 m', partial(_light, style='hatchback')),
    _T('car_with_trailer', 2, 'Car towing a 1- or 2-axle utility or cargo trailer',
       partial(_towing, styles=('sedan', 'hatchback'), max_width_m=1.8)),
    _T('suv', 3, 'Sport utility vehicle', partial(_light, style='suv')),
    _T('pickup', 3, 'Full-size pickup with an open bed', partial(_light, style='pickup')),
    _T('van', 3, 'Full-size van, standard to high roof', partial(_light, style='van')),
    _T('light_truck_with_trailer', 3, 'SUV, pickup or van towing a 1- or 2-axle trailer',
       partial(_towing, styles=('suv', 'pickup', 'van'), max_width_m=2.3)),
    _T('transit_bus', 4, '40 ft low-floor transit bus, 2 axles', _transit_bus),
    _T('school_bus', 4, 'Conventional school bus, 2 axles', _school_bus),
    _T('coach_bus', 4, '45 ft motorcoach with a tag axle, 3 axles', _coach_bus),
    _T('box_truck', 5, '2-axle box truck, dual rear tyres, conventional or cab-over',
       partial(_truck, body='box', rear_axles=('single',), heavy=False,
               body_length_m=(4.3, 7.9))),
    _T('dump_truck_3axle', 6, 'Dump truck, steer and tandem',
       partial(_truck, body='dump', rear_axles=('tandem',), wheelbase_m=(4.8, 5.6))),
    _T('concrete_mixer_3axle', 6, 'Concrete mixer, steer and tandem',
       partial(_truck, body='mixer', rear_axles=('tandem',), wheelbase_m=(5.3, 5.8))),
    _T('dump_truck_4axle', 7, 'Dump truck with a pusher axle ahead of the tandem',
       partial(_truck, body='dump', rear_axles=('pusher_tandem',), wheelbase_m=(5.8, 6.4))),
    _T('concrete_mixer_4axle', 7, 'Concrete mixer with a pusher axle or twin steer axles',
       partial(_truck, body='mixer', rear_axles=('pusher_tandem', 'twin_steer_tandem'),
               wheelbase_m=(5.8, 6.3))),
    _T('tractor_2axle_pup_trailer', 8, '2-axle tractor with a 28 ft single-axle trailer (1-1-1)',
       partial(_semi, kinds=('van',), length_m=PUP_LENGTH_M, trailer_axles=1, drive_axles=1)),
    _T('tractor_3axle_single_axle_trailer', 8,
       '3-axle tractor with a 28-34 ft single-axle trailer (1-2-1)',
       partial(_semi, kinds=('van', 'flatbed'), length_m=(8.5, 10.4), trailer_axles=1)),
    _T('tractor_2axle_tandem_trailer', 8, '2-axle tractor with a 35-48 ft tandem trailer (1-1-2)',
       partial(_semi, kinds=('van', 'flatbed'), length_m=(10.7, 14.63), drive_axles=1)),
    _T('tractor_48ft_van', 9, 'Tractor (day cab or sleeper) with a 48 ft van',
       partial(_semi, kinds=('van',), lengths_ft=(48.0,), truth=True)),
    _T('tractor_53ft_van', 9, 'Tractor (day cab or sleeper) with a 53 ft van',
       partial(_semi, kinds=('van',), lengths_ft=(53.0,), truth=True)),
    _T('tractor_reefer', 9, 'Tractor with a 48 or 53 ft reefer (fridge unit on the nose)',
       partial(_semi, kinds=('reefer',), lengths_ft=(48.0, 53.0), truth=True)),
    _T('tractor_flatbed', 9, 'Tractor with a 48 or 53 ft flatbed, with or without cargo',
       partial(_semi, kinds=('flatbed',), lengths_ft=(48.0, 53.0))),
    _T('tractor_tanker', 9, 'Tractor with a 40-43 ft cylindrical tank trailer',
       partial(_semi, kinds=('tanker',), length_m=(12.2, 13.1))),
    _T('tractor_container_chassis', 9, 'Tractor with a skeletal chassis and a 20/40/45 ft box',
       partial(_semi, kinds=('container',))),
    _T(OPEN_CARRIAGE_TEMPLATE, 9,
       'Tractor with an open-top trailer: walls, floor, tie bars, perhaps cargo',
       partial(_semi, kinds=('open_top',), length_m=(12.2, 14.63), truth=True)),
    _T('tractor_triaxle_trailer', 10, 'Tractor with a tri-axle flatbed or van (1-2-3)',
       partial(_semi, kinds=('flatbed', 'van'), lengths_ft=(48.0, 53.0), trailer_axles=3)),
    _T('tri_drive_tractor_trailer', 10, 'Tri-drive tractor with a tandem flatbed (1-3-2)',
       partial(_semi, kinds=('flatbed',), lengths_ft=(48.0, 53.0), drive_axles=3)),
    _T('double_28ft_trailers', 11, '2-axle tractor, 28 ft trailer, dolly, 28 ft pup (1-1-1-1-1)',
       partial(_multi_trailer, drive_axles=1, trailers=2)),
    _T('double_28ft_trailers_tandem_tractor', 12, '3-axle tractor pulling 28 ft doubles',
       partial(_multi_trailer, drive_axles=2, trailers=2)),
    _T('triple_28ft_trailers', 13, 'Tractor pulling three 28 ft trailers on two dollies',
       partial(_multi_trailer, drive_axles=None, trailers=3)),
    _T('rocky_mountain_double', 13, 'Tractor, 48 ft tandem semitrailer, dolly, 28 ft pup',
       partial(_multi_trailer, drive_axles=2, trailers=2, lead_ft=48.0)),
    _T('truck_full_trailer', 14, 'Tandem dump or box truck pulling a 2-axle full trailer',
       _truck_full_trailer),
)})
"""Every template by name."""


def templates_for_class(fhwa_class: int) -> list[str]:
    """Names of the templates of one FHWA-CA class (1..14), sorted.

    Raises:
        SimConfigError: If the class is not 1..14.

    """
    if not 1 <= fhwa_class <= 14:
        msg = f'FHWA-CA classes are 1..14, got {fhwa_class!r}'
        raise SimConfigError(msg)
    return sorted(t.name for t in TEMPLATES.values() if t.fhwa_class == fhwa_class)


def draw_vehicle(template_name: str, rng: np.random.Generator) -> VehicleShape:
    """Draw one shape from a named template.

    Raises:
        SimConfigError: If no template has that name.

    """
    template = TEMPLATES.get(template_name)
    if template is None:
        msg = f'Unknown vehicle template {template_name!r}; known: {", ".join(sorted(TEMPLATES))}'
        raise SimConfigError(msg)
    return template.build(rng)


def draw_tractor_semitrailer(template_name: str, rng: np.random.Generator,
                             ) -> tuple[VehicleShape, int, int]:
    """Draw a tractor and semitrailer of a named template, with the number of its parts and
    of its axles (front to rear) that belong to the tractor: the rest turn with the trailer.

    Raises:
        SimConfigError: If no template has that name, or it draws no tractor and semitrailer.

    """
    template = TEMPLATES.get(template_name)
    if template is None or template.fhwa_class != 9:
        msg = f'{template_name!r} is not a Class 9 template; known: {templates_for_class(9)}'
        raise SimConfigError(msg)
    b = _Builder()
    _BODIES[template_name](b, rng)
    if b.trailer_from is None:
        msg = f'{template_name!r} draws no tractor and semitrailer'
        raise SimConfigError(msg)
    return b.shape(template_name, 9), *b.trailer_from


def draw_class(fhwa_class: int, rng: np.random.Generator) -> VehicleShape:
    """Draw one shape of a class, its template chosen uniformly among the class's templates.

    Raises:
        SimConfigError: If the class is not 1..14.

    """
    names = templates_for_class(fhwa_class)
    return draw_vehicle(names[int(rng.integers(len(names)))], rng)
