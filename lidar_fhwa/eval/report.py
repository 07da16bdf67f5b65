"""The replay report (issue 2's schema) built from the recorder's per-vehicle records.

Records are plain dicts with a `kind`: `stream` (the ingest's status), `observation`,
`model`, `classification`, `carriage`, each per-vehicle one keyed by `track_id`. The same
record may arrive twice (a restarted recorder, a re-sent transient-local sample): the latest
wins. Fields a later stage fills stay `null` until it exists.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

RECORD_KINDS = ('stream', 'observation', 'model', 'classification', 'carriage')
CARRIAGE_FIELDS = ('length_m', 'width_m', 'height_m', 'floor_height_m', 'rear_corner_m',
                   'tie_bars_x_m', 'hausdorff_m', 'mae_m', 'needs_review', 'oversize')


class ReportError(Exception):
    """A record or report file cannot be read."""


def _without_nan(value: Any) -> Any:  # noqa: ANN401
    """A value unmeasured (NaN, as a message's float may carry) is null in JSON."""
    if isinstance(value, float):
        return None if not math.isfinite(value) else value
    if isinstance(value, dict):
        return {k: _without_nan(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_without_nan(v) for v in value]
    return value


class RecordLog:
    """Append-only JSON-lines file of records, each fsync'd before `append` returns, so a
    record that reached the recorder survives any crash after it."""

    def __init__(self, path: Path) -> None:
        self.path = path
        path.parent.mkdir(parents=True, exist_ok=True)
        self._file = path.open('a', encoding='utf-8')

    def append(self, record: dict[str, Any]) -> None:
        if record.get('kind') not in RECORD_KINDS:
            msg = f'record kind must be one of {RECORD_KINDS!r}, got {record.get("kind")!r}'
            raise ReportError(msg)
        self._file.write(json.dumps(_without_nan(record), allow_nan=False) + '\n')
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self) -> None:
        self._file.close()


def read_records(path: Path) -> Iterator[dict[str, Any]]:
    """Records of a JSON-lines file; a torn last line (a crash mid-write) is skipped."""
    if not path.exists():
        return
    with path.open(encoding='utf-8') as lines:
        for number, line in enumerate(lines, 1):
            try:
                record = json.loads(line)
            except json.JSONDecodeError as error:
                if line.endswith('\n'):
                    msg = f'{path}:{number}: not a JSON record: {line[:80]!r}'
                    raise ReportError(msg) from error
                return
            yield record


def _vehicle(track_id: int, parts: dict[str, dict[str, Any]]) -> dict[str, Any]:
    obs = parts.get('observation', {})
    model = parts.get('model', {})
    cls = parts.get('classification', {})
    carriage = parts.get('carriage')

    def dim(name: str) -> float | None:
        value = model.get(name, obs.get(name))
        return value if value is None else float(value)

    return {
        'id': track_id,
        't_first': obs.get('t_first'),
        't_last': obs.get('t_last'),
        't_pass': obs.get('t_pass'),
        'direction': obs.get('direction'),
        'lateral_m': obs.get('lateral_m'),
        'speed_mps': obs.get('speed_mps'),
        'length_m': dim('length_m'),
        'width_m': dim('width_m'),
        'height_m': dim('height_m'),
        'fhwa_class': cls.get('fhwa_class'),
        'class_scores': cls.get('class_scores', {}),
        'axle_count': cls.get('axle_count'),
        'axle_spacings_m': cls.get('axle_spacings_m', []),
        'frames_used': model.get('frames_used', obs.get('frames')),
        'reconstruction_rmse_m': model.get('rmse_m'),
        'carriage': None if carriage is None else {k: carriage.get(k) for k in CARRIAGE_FIELDS},
    }


def build_report(records: Iterable[dict[str, Any]], *, source: str) -> dict[str, Any]:
    """The report of one run, vehicles ordered by first appearance."""
    stream: dict[str, Any] = {}
    vehicles: dict[int, dict[str, dict[str, Any]]] = {}
    errors: list[str] = []
    for record in records:
        kind = record.get('kind')
        if kind == 'stream':
            stream = record
        elif kind in RECORD_KINDS:
            vehicles.setdefault(int(record['track_id']), {})[kind] = record
        else:
            errors.append(f'unknown record kind {kind!r}')
    t_first, t_last = stream.get('t_first'), stream.get('t_last')
    duration = (t_last - t_first) if t_first is not None and t_last is not None else 0.0
    rows = [_vehicle(track_id, parts) for track_id, parts in vehicles.items()]
    rows.sort(key=lambda v: (v['t_first'] is None, v['t_first'] or 0.0, v['id']))
    return {
        'source': stream.get('source', source),
        'frames': int(stream.get('frames', 0)),
        'frames_dropped': int(stream.get('frames_dropped', 0)),
        'duration_s': float(duration),
        'errors': list(stream.get('errors', [])) + errors,
        'vehicles': rows,
    }


def write_report(report: dict[str, Any], path: Path) -> None:
    """Write atomically: a reader never sees half a report."""
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(path.name + '.partial')
    with partial.open('w', encoding='utf-8') as out:
        json.dump(report, out, indent=1, allow_nan=False)
        out.write('\n')
        out.flush()
        os.fsync(out.fileno())
    partial.replace(path)


def _cell(value: Any, digits: int = 2) -> str:
    if value is None:
        return '-'
    if isinstance(value, float):
        return '-' if math.isnan(value) else f'{value:.{digits}f}'
    if isinstance(value, list):
        return ' '.join(_cell(v, digits) for v in value) or '-'
    return str(value)


def format_vehicle_table(report: dict[str, Any]) -> str:
    """The per-vehicle table `replay` prints, with the run's counts above it."""
    head = (f"{report['source']}: {report['frames']} frames, {report['frames_dropped']} dropped, "
            f"{report['duration_s']:.1f} s, {len(report['vehicles'])} vehicles")
    columns = ('id', 't_pass', 'direction', 'lateral_m', 'speed_mps', 'length_m', 'width_m',
               'height_m', 'fhwa_class', 'axle_count', 'axle_spacings_m')
    rows = [[_cell(v[c], 3 if c == 't_pass' else 2) for c in columns]
            for v in report['vehicles']]
    widths = [max([len(c)] + [len(r[i]) for r in rows]) for i, c in enumerate(columns)]
    lines = [head]
    if rows:
        lines.append('  '.join(c.rjust(w) for c, w in zip(columns, widths, strict=True)))
        lines += ['  '.join(x.rjust(w) for x, w in zip(r, widths, strict=True)) for r in rows]
    lines += [f'error: {e}' for e in report['errors']]
    return '\n'.join(lines)


def _aligned(columns: tuple[str, ...], rows: list[list[str]]) -> list[str]:
    widths = [max([len(c)] + [len(r[i]) for r in rows]) for i, c in enumerate(columns)]
    return ['  '.join(c.rjust(w) for c, w in zip(columns, widths, strict=True))] + [
        '  '.join(x.rjust(w) for x, w in zip(r, widths, strict=True)) for r in rows]


def format_carriage_table(report: dict[str, Any]) -> str:
    """The carriages of a report (an inspection station's replay), one row each; '' if
    none was measured."""
    columns = ('id', 'length_m', 'width_m', 'height_m', 'floor_height_m', 'tie_bars_x_m',
               'rear_corner_m', 'hausdorff_m', 'review', 'oversize')
    rows = []
    for vehicle in report['vehicles']:
        carriage = vehicle.get('carriage')
        if carriage is None:
            continue
        cells = {**carriage, 'id': vehicle['id'],
                 'review': 'yes' if carriage['needs_review'] else 'no',
                 'oversize': ' '.join(carriage['oversize'] or []) or '-'}
        rows.append([_cell(cells[c]) for c in columns])
    return '\n'.join(['carriages:', *_aligned(columns, rows)]) if rows else ''
