"""Axles from a vehicle model: where its wheels meet the road, front to rear.

The method (our own: no library reads axles from a side-view point cloud) follows the
source paper's lower profile. Along the vehicle, the lowest points form an envelope that
runs along the sills, the underside or the chassis and drops to the road at each wheel.
Each drop to the road that stands out from the envelope on both sides is a wheel; its axle
lies at the middle of the points where it touches the road, which a wheel's round bottom
spreads evenly fore and aft. Where no scan line reached a wheel's bottom (a truck's wheels,
seen from a roadside sensor, often), the lowest line across its face leaves a floor a little
above the road instead: a wheel when it is as long as a tyre's chord, which a mud flap,
landing gear or a low skirt is not. Higher still (a far-lane truck's lowest scan line may
cross its tyres 0.3-0.45 m up), fuel tanks, steps, skirts and a bus's flank leave floors as
long; there a wheel is told by its shape: the vehicle's near side above the floor is a
tyre's face, a disc standing on the road.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.ndimage import grey_opening
from scipy.signal import find_peaks

from lidar_fhwa.core.checks import check_ranges
from lidar_fhwa.core.errors import AxleError

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class AxleConfig:
    """How wheels are found in a model's lower envelope.

    Attributes:
        bin_m: Envelope bins along the vehicle [m].
        contact_m: A wheel whose lowest points lie below this height touched the road [m];
            a sill or a low bumper may come down to 0.15-0.25 m, but no lower between the
            wheels.
        max_floor_m: A higher valley, up to this height, is a wheel whose bottom no scan
            line reached [m] when its floor is as long as a tyre's chord
            (``floor_width_m``). Without that test higher valleys are mostly mud flaps,
            tanks and landing gear: 38 of 120 simulated trucks (seeds 1 and 3) overcounted.
            Above 0.3 m hang the bottoms of fuel tanks, as long as a tyre: at 0.4 m, 11 of
            160 overcounted, against none.
        floor_band_m: The floor is where the envelope stays within this of the valley's
            bottom [m]: the lowest scan line across a tyre's face is slanted and broken.
        floor_width_m: The floor's least and greatest length [m]: a tyre's chord at the
            height of its lowest scan line (0.7-0.9 m for a truck's at 0.15-0.3 m), which
            the floor's broken line may overrun or fall short of. Landing gear and mud
            flaps are shorter (the least length alone left 3 of those 38 overcounts), a
            low side skirt or a bus's belly longer (the rest). With both, 117 of the 120
            trucks had their axle count right, against 104 with ``contact_m`` alone.
        gap_m: Upward spikes of the envelope up to this long are bins that no low scan
            line crossed, and are filled where a floor is measured (not where valleys
            are found: a car's wheel stands out from its sill by as little as 0.15 m,
            and some of that is such spikes) [m].
        min_prominence_m: The envelope must rise at least this much on both sides of a
            wheel [m]: about the gap between a car's wheel bottom and its sill. At 0.06 m
            the dips of noisy far-lane models counted as wheels: replayed simulated bags
            gave the right axle count for 59 of 113 vehicles, at 0.15 m 78 (with
            ``min_spacing_m`` 0.95).
        min_width_m: ... and stay down over at least this length [m] (one bin: a wheel
            seen in few frames may touch the road in one).
        min_spacing_m: Two wheels whose axles are closer than this are one [m]: a wheel
            often shows a dip at each end of its contact, 0.5-0.9 m apart, but each dip's
            contact gives nearly the same axle (on simulated passes 0.5-0.75 m gave the
            same counts, 0.4 m doubled a wheel). Then a car trailer's close pair
            (0.85-1.0 m) stays two axles, which 0.95 m made one; tandems are over 1.02 m
            apart (40 in).
        contact_band_m: A wheel touches the road where the envelope stays within this
            height of its lowest [m] ...
        contact_half_m: ... up to this far each way along the vehicle from its valley, or
            from its floor's middle [m]; under half the shortest tandem (1.02 m), so that a
            neighbour stays out.
        dual_width_m: A wheel whose near-side contact points spread wider than this across
            the vehicle has dual tyres [m]. Weak evidence from the side: 2 in 3 dual axles
            look single in simulated passes, but a single one never looked dual.
        max_face_floor_m: A valley higher than ``max_floor_m``, up to this, is a wheel where
            the vehicle's near side above its floor is a tyre's face [m] (``tyre_*``, below);
            its floor may run on past a chord (a concrete mixer's low rear overhang). On
            simulated passes of seeds 11-14 (980) it gave 4 more trucks their axle count
            and none fewer; 0.55 m gave the same.
        max_face_run_m: A floor up to ``max_floor_m`` high that is no tyre's chord is
            judged by its face as well, as a higher one is, where it is at most this long
            [m]; a shorter one over a chord's least length around it. Under a tractor's
            drive tandem and a triaxle's first axle a chassis part as low ran such floors
            to 1.25-1.35 m (simulated seeds 13 and 17); behind a van's last axle bins no
            low line crossed broke one to 0.05-0.1 m (seed 13). A motorcycle's underside
            runs 2.25 m. On seeds 11-16 (1260 passes) it gave two more trucks their axle
            count and five their spacings closer to the truth, and none fewer or further.
        tyre_radius_m: A truck tyre's radius at the large end (22.5-inch wheels: 0.5-0.53 m)
            [m]; a smaller tyre's face lies within its circle as well. At 0.5 m the
            simulated tyres (0.5-0.525 m) overran the circle and the mixer was lost; at
            0.47 m 14 more of seeds 11-14's passes were wrong, at 0.56 m one.
        tyre_margin_m: The face's points lie within the radius plus this of its centre,
            at the radius above the road [m] (range noise, blur); a square twice this wider
            on each side and higher than the tyre is searched for points outside. A body
            flush with the side within that square (under 1.16 m) hides a tyre from the
            test; the simulated trailers' floors stand higher. Up to the tyre's top only:
            on seeds 11-14, 22 more vehicles with their axle count wrong.
        side_band_m: The near side is the points within this of its outermost at wheel
            height [m]: tyre faces, skirts, steps; landing gear stands further in.
        max_outside_share: At most this share of the near side's points in that square lie
            outside the circle ...
        min_face_fill: ... and at least this share of the 0.1 m cells within the circle,
            above the floor, hold a point. On the chord-long floors 0.3-0.45 m up of seeds
            11-14, away from the axles read (5 tyres with a face seen, 254 other parts):
            tyres 0.0 outside, 0.70-0.93 filled; other parts filled over 0.55 at least 0.21
            outside, and those under 0.09 outside filled at most 0.35.

    """

    bin_m: float = 0.05
    contact_m: float = 0.15
    max_floor_m: float = 0.3
    floor_band_m: float = 0.25
    floor_width_m: tuple[float, float] = (0.5, 1.2)
    gap_m: float = 0.1
    min_prominence_m: float = 0.15
    min_width_m: float = 0.05
    min_spacing_m: float = 0.7
    contact_band_m: float = 0.12
    contact_half_m: float = 0.45
    dual_width_m: float = 0.3
    max_face_floor_m: float = 0.45
    max_face_run_m: float = 1.5
    tyre_radius_m: float = 0.53
    tyre_margin_m: float = 0.05
    side_band_m: float = 0.1
    max_outside_share: float = 0.05
    min_face_fill: float = 0.55

    def __post_init__(self) -> None:
        """Check the values once."""
        check_ranges(self, {
            'bin_m': 0 < self.bin_m <= 0.5,
            'contact_m': 0 < self.contact_m <= 1,
            'max_floor_m': self.contact_m <= self.max_floor_m <= 1,
            'floor_band_m': self.floor_band_m > 0,
            'floor_width_m': 0 <= self.floor_width_m[0] <= self.floor_width_m[1],
            'gap_m': self.gap_m >= 0,
            'min_prominence_m': self.min_prominence_m > 0,
            'min_width_m': self.min_width_m >= 0,
            'min_spacing_m': self.min_spacing_m > 0,
            'contact_band_m': self.contact_band_m > 0,
            'contact_half_m': self.contact_half_m > 0,
            'dual_width_m': self.dual_width_m > 0,
            'max_face_floor_m': self.max_floor_m <= self.max_face_floor_m <= 1,
            'max_face_run_m': self.max_face_run_m >= self.floor_width_m[1],
            'tyre_radius_m': 0 < self.tyre_radius_m <= 1,
            'tyre_margin_m': 0 <= self.tyre_margin_m < self.tyre_radius_m,
            'side_band_m': self.side_band_m > 0,
            'max_outside_share': 0 <= self.max_outside_share <= 1,
            'min_face_fill': 0 <= self.min_face_fill <= 1,
        })


@dataclass(frozen=True)
class Axles:
    """The axles of one vehicle, front to rear.

    Attributes:
        positions_m: Vehicle-frame x of each axle [m] (front positive).
        dual_tires: Per axle: dual tyres seen.

    """

    positions_m: tuple[float, ...]
    dual_tires: tuple[bool, ...]

    @property
    def count(self) -> int:
        return len(self.positions_m)

    @property
    def spacings_m(self) -> tuple[float, ...]:
        """Centre-to-centre distances, front to rear [m] (count - 1 of them)."""
        front, rear = self.positions_m[:-1], self.positions_m[1:]
        return tuple(float(a - b) for a, b in zip(front, rear, strict=True))


def near_side(lateral_offset_m: float, direction: int) -> int:
    """The sign of vehicle-frame y on the side facing the sensor (at road y = 0).

    The vehicle frame's y is road y for a vehicle driving along +x, and minus it for one
    driving along -x.
    """
    return 1 if -np.sign(lateral_offset_m) * direction >= 0 else -1


def lower_envelope(points: FloatArray, bin_m: float) -> tuple[float, FloatArray]:
    """The second-lowest height in each bin along x, NaN where a bin holds under two points.

    The second, not the lowest: one stray point near the road is no wheel. Returns the x
    of the first bin's start and the envelope.
    """
    x0 = float(points[:, 0].min())
    bins = ((points[:, 0] - x0) / bin_m).astype(np.int64)
    order = np.lexsort((points[:, 2], bins))
    sorted_bins, heights = bins[order], points[order, 2]
    edges = np.arange(int(bins.max()) + 1)
    first = np.searchsorted(sorted_bins, edges)
    count = np.searchsorted(sorted_bins, edges, side='right') - first
    envelope = np.full(len(edges), np.nan)
    enough = count >= 2
    envelope[enough] = heights[first[enough] + 1]
    return x0, envelope


def detect_axles(points: npt.ArrayLike, *, near: int,
                 config: AxleConfig = AxleConfig()) -> Axles:  # noqa: B008
    """The axles of a model in the vehicle frame (x forward, z up from the road).

    Args:
        points: (N, 3) model points [m].
        near: The sign of y on the side facing the sensor (`near_side`): only that side's
            wheels are judged for dual tyres, as the far side's are seen through the gap
            under the body, if at all.
        config: Detection settings.

    Raises:
        AxleError: If the points are not (N, 3), not finite, or fewer than three.

    """
    xyz = np.asarray(points, dtype=np.float64)
    if xyz.ndim != 2 or xyz.shape[1] != 3 or len(xyz) < 3 or not np.isfinite(xyz).all():
        msg = f'axles need (N >= 3, 3) finite points, got shape {xyz.shape}'
        raise AxleError(msg)
    x0, envelope = lower_envelope(xyz, config.bin_m)
    envelope = np.where(np.isnan(envelope), np.nanmax(envelope), envelope)
    # Only a floor is measured on the envelope with its gaps filled.
    gap = round(config.gap_m / config.bin_m)
    filled = grey_opening(envelope, size=gap + 1) if gap else envelope
    valleys = wheel_valleys(envelope, config)
    contact_reach = int(config.contact_half_m / config.bin_m)
    floor_reach = int(config.floor_width_m[1] / config.bin_m) + 1
    wheels: list[tuple[float, float, bool]] = []  # bottom, axle, dual
    side = None  # the near side's points at wheel height, once a face is to be judged
    for k in valleys:
        bottom = float(envelope[k])
        if bottom <= config.contact_m:
            run = _run(envelope, k, bottom + config.contact_band_m, contact_reach)
        elif bottom <= config.max_floor_m and (found := _floor(filled, k, bottom, floor_reach,
                                                                config)) is not None:
            run = found
        elif bottom <= config.max_face_floor_m:
            low, high = _run(filled, k, bottom + config.floor_band_m, floor_reach)
            start, end = x0 + low * config.bin_m, x0 + (high + 1) * config.bin_m
            if bottom <= config.max_floor_m:
                # A low floor that is no chord: judged by its face if not much longer than
                # one, and at least over a chord's least length if shorter (broken up by
                # bins no low scan line crossed).
                if end - start > config.max_face_run_m:
                    continue
                middle, least = (start + end) / 2, config.floor_width_m[0] / 2
                start, end = min(start, middle - least), max(end, middle + least)
            if side is None:
                side = _near_side_points(xyz, near, config)
            axle = _tyre_face(side, start, end, bottom, config)
            if axle is not None:
                wheels.append((bottom, axle, False))  # no contact to judge dual tyres by
            continue
        else:
            continue
        wheels.append((bottom, *_contact(xyz, x0 + (run[0] + run[1] + 1) / 2 * config.bin_m,
                                         bottom, near, config)))
    kept: list[tuple[float, float, bool]] = []
    for wheel in sorted(wheels):  # deepest first: it wins over a shallower one beside it
        if all(abs(wheel[1] - other[1]) >= config.min_spacing_m for other in kept):
            kept.append(wheel)
    kept.sort(key=lambda wheel: -wheel[1])
    return Axles(tuple(w[1] for w in kept), tuple(w[2] for w in kept))


def wheel_valleys(envelope: FloatArray, config: AxleConfig = AxleConfig(),  # noqa: B008
                  ) -> npt.NDArray[np.int64]:
    """Bins of the envelope (empty bins filled with its highest) where a wheel may drop to
    the road: dips at least ``min_prominence_m`` deep on both sides.

    An empty bin is no wheel. No smoothing: a wheel seen in few frames may touch the road in
    a single bin (a median of three lost 3 in 84 simulated axle counts), and where the scan
    lines hit a wheel bottom unevenly the deepest of its dips wins.
    """
    valleys, _ = find_peaks(-envelope, prominence=config.min_prominence_m,
                            width=config.min_width_m / config.bin_m)
    return valleys


def _floor(filled: FloatArray, k: int, bottom: float, reach: int, config: AxleConfig,
           ) -> tuple[int, int] | None:
    """The floor around valley ``k`` as long as a tyre's chord, or None.

    Within ``floor_band_m`` of its bottom first. A floor that runs on past a chord there may
    be the two wheels of a tandem with low chassis parts between them: within the tighter
    ``contact_band_m`` it is one wheel's own, if beside one of its ends the envelope rises
    past the loose band within a chord's least length (the tyre's outer edge, up to the
    body). A bus's belly, as low, stays low there.
    """
    run = _run(filled, k, bottom + config.floor_band_m, reach)
    length = (run[1] - run[0] + 1) * config.bin_m
    if length <= config.floor_width_m[1]:
        return run if length >= config.floor_width_m[0] else None
    run = _run(filled, k, bottom + config.contact_band_m, reach)
    length = (run[1] - run[0] + 1) * config.bin_m
    if not config.floor_width_m[0] <= length <= config.floor_width_m[1]:
        return None
    beside = round(config.floor_width_m[0] / config.bin_m)
    edges = (filled[max(run[0] - beside, 0):run[0]], filled[run[1] + 1:run[1] + 1 + beside])
    rises = any(len(e) and e.max() > bottom + config.floor_band_m for e in edges)
    return run if rises else None


def _near_side_points(xyz: FloatArray, near: int, config: AxleConfig) -> FloatArray:
    """The points on the vehicle's near side at wheel height (up to a tyre's top and
    margin), within ``side_band_m`` of its outermost: the 99th percentile of |y| below
    ``SIDE_TOP_M``."""
    near_points = xyz[xyz[:, 1] * near > 0]
    below = near_points[near_points[:, 2] < SIDE_TOP_M]
    if len(below) == 0:
        return below
    outermost = float(np.percentile(np.abs(below[:, 1]), 99))
    wheel_height = near_points[near_points[:, 2] < 2 * (config.tyre_radius_m
                                                        + config.tyre_margin_m)]
    return wheel_height[np.abs(wheel_height[:, 1]) >= outermost - config.side_band_m]


SIDE_TOP_M = 1.5
"""The vehicle's side is measured below this [m]: its body, tyres and steps, not its
mirrors. Tried on seeds 11-14's passes: at 1.3 m (and at a tyre's top) a concrete mixer's
front overhang read as a tyre, at 2 m a truck's; either way one more truck of 980 wrong."""


FACE_CELL_M = 0.1
"""Cells of a tyre's face that must hold points: a few scan lines' spacing on a near-lane
truck's side."""


def _tyre_face(side: FloatArray, start: float, end: float, bottom: float,
               config: AxleConfig) -> float | None:
    """The axle of a tyre whose face stands above the floor from ``start`` to ``end``
    (vehicle-frame x [m], its bottom ``bottom`` up), or None.

    Our own test: the near side's points around a tyre fill a disc of ``tyre_radius_m`` on
    the road and stay within it; a panel (a cab step, a skirt, a bus's flank) fills the
    square around the disc as well, a sparse part leaves the disc empty. The centre is
    searched in ``bin_m`` steps at least half a floor's least length in from its ends (a
    floor may overrun the tyre's chord); the fullest disc's points give the axle, at
    their median x.
    """
    if end - start < config.floor_width_m[0]:
        return None
    r, margin = config.tyre_radius_m, config.tyre_margin_m
    x_edges = np.arange(-r, r + FACE_CELL_M / 2, FACE_CELL_M)
    z_edges = np.arange(bottom, 2 * r, FACE_CELL_M)
    cell_x, cell_z = np.meshgrid((x_edges[:-1] + x_edges[1:]) / 2,
                                 (z_edges[:-1] + z_edges[1:]) / 2, indexing='ij')
    in_disc = np.hypot(cell_x, cell_z - r) < r - margin
    if not in_disc.any():
        return None
    square = r + 2 * margin
    around = side[(side[:, 0] > start - square) & (side[:, 0] < end + square)
                  & (side[:, 2] > bottom)]
    inset = config.floor_width_m[0] / 2
    first, last = start + inset, end - inset
    centres = (np.arange(first, last + 1e-9, config.bin_m) if last >= first
               else np.array([(start + end) / 2]))
    best: tuple[float, float] | None = None  # fill, axle
    for centre in centres:
        dx = around[:, 0] - centre
        near_tyre = np.abs(dx) < square
        if not near_tyre.any():
            continue
        dx, z = dx[near_tyre], around[near_tyre, 2]
        inside = np.hypot(dx, z - r) <= r + margin
        if 1 - inside.mean() > config.max_outside_share:
            continue
        counts, _, _ = np.histogram2d(dx[inside], z[inside], bins=(x_edges, z_edges))
        fill = float((counts[in_disc] > 0).mean())
        if fill >= config.min_face_fill and (best is None or fill > best[0]):
            best = (fill, float(centre + np.median(dx[inside])))
    return None if best is None else best[1]


def _run(envelope: FloatArray, k: int, limit: float, reach: int) -> tuple[int, int]:
    """The first and last bin of the stretch around bin ``k`` below ``limit``.

    A one-bin gap is bridged; the stretch ends ``reach`` bins each way at most.
    """
    low = high = k
    last = len(envelope) - 1
    while k - low < reach and low > 0 and (envelope[low - 1] <= limit
                                           or envelope[max(low - 2, 0)] <= limit):
        low -= 1
    while high - k < reach and high < last and (envelope[high + 1] <= limit
                                                or envelope[min(high + 2, last)] <= limit):
        high += 1
    return low, high


def _contact(xyz: FloatArray, middle: float, bottom: float, near: int,
             config: AxleConfig) -> tuple[float, bool]:
    """One wheel's axle position and dual-tyre evidence, from where it touches the road.

    ``middle`` is that of the stretch around the valley where the envelope stays near its
    bottom: for a wheel that touched the road, within ``contact_band_m`` and at most
    ``contact_half_m`` each way (a car's wheel often shows two dips, one at each end of its
    contact); for a floor, the floor. The points below the band within ``contact_half_m``
    of it are the contact; the axle lies at the middle of their 5-95 % range along the
    vehicle, which a stray point cannot move.
    """
    limit = bottom + config.contact_band_m
    contact = xyz[(np.abs(xyz[:, 0] - middle) < config.contact_half_m) & (xyz[:, 2] < limit)]
    if len(contact) < 3:
        return middle, False
    side = np.abs(contact[contact[:, 1] * near > 0, 1])
    dual = len(side) > 5 and float(np.ptp(np.percentile(side, [5, 95]))) > config.dual_width_m
    return float(np.percentile(contact[:, 0], [5, 95]).mean()), dual
