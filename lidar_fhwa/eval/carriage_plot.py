"""Picture of one inspected carriage: the fitted carriage over the model's points.

Side view (x-z) and top view (x-y) in the carriage frame (x from the rear edge along the
carriage, y left, z up): the points, the fitted outline (the side, rear, front, floor and
top planes are its edges), each tie bar as a vertical line, the right-rear top corner, and
the dimensions and quality written on it. A person sees at once whether the outline sits on
the walls, whether a bar was missed or a load taken for one, and why a measurement was
flagged for review.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt

from ..core.inspection import CarriageMeasurement
from ..core.size_limits import OversizeAlarm

DRAWN_POINTS = 60_000
"""At most this many points are drawn (evenly thinned): a 1 M point model draws slowly and
shows no more."""


def carriage_frame_points(points: npt.ArrayLike,
                          measurement: CarriageMeasurement) -> npt.NDArray[np.float64]:
    """(N, 3) model points (vehicle frame) in the measurement's carriage frame [m]."""
    xyz = np.asarray(points, dtype=np.float64)
    T = np.linalg.inv(measurement.T_vehicle_carriage)
    return xyz @ T[:3, :3].T + T[:3, 3]


def carriage_title(track_id: int, alarms: Sequence[OversizeAlarm]) -> str:
    """A picture's first line: the vehicle's track and the limits it is over."""
    over = '; '.join(f'OVERSIZE {a.dimension.removesuffix("_m")} {a.measured:.2f} m > '
                     f'{a.limit:.2f} m ({a.profile}, margin {a.margin:.2f} m)' for a in alarms)
    return f'track {track_id}: {over or "within every limit checked"}'


def _caption(m: CarriageMeasurement) -> str:
    bars = ', '.join(f'{x:.2f}' for x in m.tie_bars_x_m) or 'none'
    review = f'REVIEW ({", ".join(m.review_reasons)})' if m.needs_review else 'no review'
    return (f'{"open" if m.open_top else "closed"} carriage: L {m.length_m:.3f} m, '
            f'W {m.width_m:.3f} m, H {m.height_m:.3f} m (load top {m.overall_height_m:.3f} m), '
            f'floor {m.floor_height_m:.3f} m; tie bars from the rear [m]: {bars}\n'
            f'Hausdorff {m.hausdorff_m:.3f} m, MAE {m.mae_m:.3f} m, {m.points_used} points, '
            f'{m.dust_removed} removed as dust: {review}')


def plot_carriage(points: npt.ArrayLike, measurement: CarriageMeasurement, out: str | Path,
                  *, title: str = '') -> Path:
    """Write the picture of ``measurement`` over the model ``points`` (vehicle frame) to the
    PNG ``out``; returns its path."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    m = measurement
    local = carriage_frame_points(points, m)
    near = (local[:, 0] > -1.0) & (local[:, 0] < m.length_m + 1.0)
    local = local[near][::max(1, int(near.sum()) // DRAWN_POINTS)]
    half = m.width_m / 2 if np.isfinite(m.width_m) else 1.3
    # Both views to one scale, one above the other: each panel as tall as its view needs,
    # so that a bar or an edge lies at the same x in both.
    along = (-1.0, m.length_m + 1.0)
    heights = (min(0.0, np.nan_to_num(m.floor_height_m)) - 0.3,
               np.nanmax([m.height_m, m.overall_height_m, 1.0]) + 0.4)
    across = (-half - 0.5, half + 0.5)
    scale = 12.5 / (along[1] - along[0])  # inches a metre
    fig, axes = plt.subplots(
        2, 1, sharex=True, layout='constrained',
        figsize=(14, 2.2 + scale * (heights[1] - heights[0] + across[1] - across[0])),
        gridspec_kw={'height_ratios': [heights[1] - heights[0], across[1] - across[0]]})
    side, top = axes
    side.set_xlim(*along)
    side.set_ylim(*heights)
    top.set_ylim(*across)
    side.scatter(local[:, 0], local[:, 2], s=0.3, c='0.55', linewidths=0)
    side.plot([0, m.length_m, m.length_m, 0, 0],
              [m.floor_height_m, m.floor_height_m, m.height_m, m.height_m, m.floor_height_m],
              color='tab:blue', lw=1.2, label='fitted carriage')
    if m.overall_height_m > m.height_m + 0.02:
        side.axhline(m.overall_height_m, color='tab:orange', lw=0.8, ls=':',
                     label=f'load top {m.overall_height_m:.2f} m')
    top.scatter(local[:, 0], local[:, 1], s=0.3, c='0.55', linewidths=0)
    top.plot([0, m.length_m, m.length_m, 0, 0], [-half, -half, half, half, -half],
             color='tab:blue', lw=1.2)
    for k, x in enumerate(m.tie_bars_x_m):
        for ax in axes:
            ax.axvline(x, color='tab:red', lw=0.9, ls='--',
                       label='tie bars' if k == 0 and ax is side else None)
        side.annotate(f'{x:.2f}', (x, m.height_m), xytext=(0, 6), textcoords='offset points',
                      ha='center', fontsize=8, color='tab:red')
    side.plot([0], [m.height_m], 'o', color='tab:green', label='right-rear top corner')
    top.plot([0], [-half], 'o', color='tab:green')
    side.annotate(f'L {m.length_m:.3f} m', (m.length_m / 2, m.floor_height_m),
                  xytext=(0, -14), textcoords='offset points', ha='center', fontsize=9)
    side.annotate(f'H {m.height_m:.3f} m', (m.length_m, m.height_m), xytext=(6, -4),
                  textcoords='offset points', fontsize=9)
    side.annotate(f'floor {m.floor_height_m:.3f} m', (m.length_m, m.floor_height_m),
                  xytext=(6, -4), textcoords='offset points', fontsize=9)
    top.annotate(f'W {m.width_m:.3f} m', (m.length_m, 0.0), xytext=(6, 0),
                 textcoords='offset points', fontsize=9)
    side.set_ylabel('z [m]')
    side.tick_params(labelbottom=True)
    top.set_ylabel('y [m] (left up)')
    top.set_xlabel('carriage x from the rear edge [m]')
    for ax, name in ((side, 'side'), (top, 'top')):
        ax.set_aspect('equal')
        ax.set_title(f'{name} view', fontsize=10)
    side.legend(loc='upper left', fontsize=8)
    fig.suptitle((f'{title}\n' if title else '') + _caption(m), fontsize=9)
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
