"""The replay report from the recorder's records."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from lidar_fhwa.eval.report import (
    RecordLog,
    ReportError,
    build_report,
    format_carriage_table,
    format_vehicle_table,
    read_records,
    write_report,
)

STREAM = {'kind': 'stream', 'source': 'bag:x', 'frames': 12, 'frames_dropped': 1,
          'finished': True, 't_first': 100.0, 't_last': 101.1, 'errors': ['1 x empty frame']}
OBS = {'kind': 'observation', 'track_id': 4, 't_first': 100.2, 't_last': 100.9, 't_pass': 100.5,
       'direction': 1, 'lateral_m': 4.2, 'speed_mps': 12.5, 'length_m': 4.4, 'width_m': 1.8,
       'height_m': 1.5, 'frames': 7}


def test_a_vehicle_seen_only_by_tracking_has_later_fields_null() -> None:
    report = build_report([STREAM, OBS], source='unused')
    assert report['frames'] == 12 and report['frames_dropped'] == 1
    assert report['duration_s'] == pytest.approx(1.1)
    (vehicle,) = report['vehicles']
    assert vehicle['id'] == 4 and vehicle['speed_mps'] == 12.5 and vehicle['frames_used'] == 7
    assert vehicle['fhwa_class'] is None and vehicle['carriage'] is None
    assert vehicle['class_scores'] == {} and vehicle['axle_spacings_m'] == []


def test_later_stages_fill_their_fields_and_the_model_dimensions_win() -> None:
    model = {'kind': 'model', 'track_id': 4, 'frames_used': 6, 'rmse_m': 0.02,
             'length_m': 4.6, 'width_m': 1.8, 'height_m': 1.5}
    cls = {'kind': 'classification', 'track_id': 4, 'fhwa_class': 2, 'class_scores': {'2': 0.9},
           'axle_count': 2, 'axle_spacings_m': [2.7]}
    (vehicle,) = build_report([STREAM, OBS, model, cls], source='')['vehicles']
    assert vehicle['length_m'] == 4.6 and vehicle['frames_used'] == 6
    assert vehicle['fhwa_class'] == 2 and vehicle['axle_spacings_m'] == [2.7]
    table = format_vehicle_table(build_report([STREAM, OBS], source=''))
    assert 'bag:x: 12 frames, 1 dropped' in table


def test_records_survive_a_torn_last_line(tmp_path: Path) -> None:
    log = RecordLog(tmp_path / 'r.jsonl')
    log.append(OBS)
    log.close()
    with (tmp_path / 'r.jsonl').open('a') as out:
        out.write('{"kind": "obs')  # a crash mid-write
    assert list(read_records(tmp_path / 'r.jsonl')) == [OBS]


def test_a_corrupt_record_in_the_middle_is_an_error_naming_the_line(tmp_path: Path) -> None:
    (tmp_path / 'r.jsonl').write_text(json.dumps(OBS) + '\nnot json\n')
    with pytest.raises(ReportError, match=r'r.jsonl:2'):
        list(read_records(tmp_path / 'r.jsonl'))


def test_an_unknown_record_kind_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ReportError, match="'wrong'"):
        RecordLog(tmp_path / 'r.jsonl').append({'kind': 'wrong'})


def test_write_report_leaves_no_partial_file(tmp_path: Path) -> None:
    write_report(build_report([STREAM], source=''), tmp_path / 'report.json')
    assert [p.name for p in tmp_path.iterdir()] == ['report.json']


CARRIAGE = {'kind': 'carriage', 'track_id': 4, 'length_m': 13.1, 'width_m': float('nan'),
            'height_m': 3.05, 'floor_height_m': 1.28, 'rear_corner_m': [-8.5, -1.3, 3.05],
            'tie_bars_x_m': [1.2, 6.6], 'hausdorff_m': float('nan'), 'mae_m': 0.02,
            'needs_review': True, 'oversize': ['length']}


def test_an_unmeasured_dimension_is_recorded_as_null_and_the_carriage_tabled(
        tmp_path: Path) -> None:
    log = RecordLog(tmp_path / 'r.jsonl')
    log.append(CARRIAGE)  # NaN, as a message's float may carry: no crash, a null
    log.close()
    (record,) = read_records(tmp_path / 'r.jsonl')
    assert record['width_m'] is None and record['hausdorff_m'] is None
    report = build_report([STREAM, OBS, record], source='')
    assert report['vehicles'][0]['carriage']['width_m'] is None
    table = format_carriage_table(report).splitlines()
    assert table[0] == 'carriages:' and table[1].split()[:3] == ['id', 'length_m', 'width_m']
    assert table[2].split() == ['4', '13.10', '-', '3.05', '1.28', '1.20', '6.60', '-8.50',
                                '-1.30', '3.05', '-', 'yes', 'length']
    assert format_carriage_table(build_report([STREAM, OBS], source='')) == ''
