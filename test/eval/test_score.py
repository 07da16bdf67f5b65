"""Scoring a replay report against ground truth: each corruption of a perfect report shows
exactly its own effect."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scene_bags import EXPECTED_IDS, START_NS, write_objects_bag

from lidar_fhwa.eval.errors import ScoreInputError
from lidar_fhwa.eval.score import ScoreConfig, load_report, match_report, score_report
from lidar_fhwa.eval.stages import read_recorded_stages
from lidar_fhwa.eval.summary import SCORE_FILES, format_summary, score_markdown, write_score

N = len(EXPECTED_IDS)
T0 = START_NS * 1e-9


def by_id(report: dict, vehicle_id: int) -> dict:
    return next(v for v in report['vehicles'] if v['id'] == vehicle_id)


def test_a_report_that_reproduces_the_truth_gives_perfect_figures(truth, perfect_report) -> None:
    score = score_report(perfect_report, truth)
    det = score['detection']
    assert det['recall'] == 1.0 and det['precision'] == 1.0 and det['count_error'] == 0
    assert det['hits'] == N and det['false_positives'] == 0 and det['missed'] == 0
    cls = score['classification']
    counts = np.array(cls['counts'])
    assert np.trace(counts) == counts.sum() == N
    for row in cls['per_class']:
        if row['truth']:
            assert row['ccr'] == 1.0 and row['precision'] == 1.0
    assert cls['mean_ccr'] == 1.0 and cls['accuracy'] == 1.0 and cls['missing'] == 0
    errors = [det['pass_time_error_s'], det['lateral_error_m'], *score['dimensions'].values(),
              score['axles']['spacing_error_m']]
    errors += [score['carriage'][k] for k in ('length_m', 'width_m', 'height_m',
                                              'floor_height_m', 'tie_bars_x_m', 'rear_corner_m')]
    for stats in errors:
        assert stats['n'] > 0 and stats['missing'] == 0
        assert stats['mean_abs'] == pytest.approx(0.0, abs=1e-6)
    assert score['axles']['count_accuracy'] == 1.0
    assert score['tracking'] == {'available': False, 'reason': 'no --tracks bag given'}


def test_one_vehicle_removed_drops_recall_by_exactly_one_in_n(truth, perfect_report) -> None:
    perfect_report['vehicles'] = [v for v in perfect_report['vehicles'] if v['id'] != 4]
    det = score_report(perfect_report, truth)['detection']
    assert det['recall'] == pytest.approx(1.0 - 1.0 / N)
    assert det['count_error'] == -1 and det['precision'] == 1.0
    assert score_report(perfect_report, truth)['matches']['missed'] == [4]


def test_one_extra_vehicle_gives_precision_n_over_n_plus_1(truth, perfect_report) -> None:
    ghost = dict(by_id(perfect_report, 1), id=99, t_pass=T0 + 7.5)  # nothing passes then
    perfect_report['vehicles'].append(ghost)
    score = score_report(perfect_report, truth)
    det = score['detection']
    assert det['precision'] == pytest.approx(N / (N + 1))
    assert det['recall'] == 1.0 and det['count_error'] == 1 and det['false_positives'] == 1
    assert score['matches']['false_positives'] == [99]


def test_a_class_9_reported_as_8_shows_in_exactly_one_cell(truth, perfect_report) -> None:
    by_id(perfect_report, 4)['fhwa_class'] = 8
    cls = score_report(perfect_report, truth)['classification']
    counts = np.array(cls['counts'])
    expected = np.zeros((14, 14), dtype=int)
    for c in (2, 5, 8, 9, 14):
        expected[c - 1, c - 1] = 1
    expected[8, 8] = 1  # the other Class 9
    expected[8, 7] = 1  # truth 9, reported 8
    assert (counts == expected).all()
    rows = {r['class']: r for r in cls['per_class']}
    assert rows['9']['ccr'] == 0.5 and rows['9']['precision'] == 1.0
    assert rows['8']['ccr'] == 1.0 and rows['8']['precision'] == 0.5
    assert cls['row_normalised'][8][7] == 0.5 and cls['column_normalised'][8][7] == 0.5
    assert cls['mean_ccr'] == pytest.approx((1 + 1 + 1 + 0.5 + 1) / 5)
    assert cls['accuracy'] == pytest.approx(5 / 6)
    assert rows['9']['paper_ccr'] == 0.99 and cls['paper']['mean_ccr'] == 0.79


def test_lengths_all_0_3_m_long_give_a_mean_length_error_of_0_3(truth, perfect_report) -> None:
    for v in perfect_report['vehicles']:
        v['length_m'] += 0.3
    dims = score_report(perfect_report, truth)['dimensions']
    assert dims['length_m']['n'] == N
    for key in ('mean', 'mean_abs', 'median_abs', 'p95_abs', 'max_abs'):
        assert dims['length_m'][key] == pytest.approx(0.3, abs=1e-6)
    assert dims['width_m']['mean_abs'] == pytest.approx(0.0, abs=1e-6)


def test_a_matched_dont_care_vehicle_is_not_a_false_positive(truth, perfect_report) -> None:
    sparse, gone = truth.vehicle(7), truth.vehicle(8)
    for v in (sparse, gone):  # 7: too few points; 8: passed x = 0 before the bag began
        row = dict(by_id(perfect_report, 1), id=v.id, t_pass=v.t_pass_extrapolated,
                   lateral_m=v.lateral_m)
        perfect_report['vehicles'].append(row)
    score = score_report(perfect_report, truth)
    det = score['detection']
    assert det['dont_care_matched'] == 2 and det['false_positives'] == 0
    assert det['precision'] == 1.0 and det['recall'] == 1.0 and det['count_error'] == 0
    assert det['reported'] == N + 2
    assert {m['truth_id'] for m in score['matches']['dont_care']} == {7, 8}


def test_a_dont_care_vehicle_cannot_take_the_report_of_an_expected_one(truth) -> None:
    # One report half way between expected vehicle 4 (lateral 4) and don't-care 7 (7.5):
    # both are inside the gates, and 7 is nearer in time; the expected vehicle gets it.
    report = {'vehicles': [{'id': 1, 't_pass': T0 + 3.1, 'direction': 1, 'lateral_m': 5.6}]}
    matches = match_report(report, truth)
    assert matches.hits == ((0, 4),) and matches.dont_care == ()


def test_null_fields_are_missing_not_errors_of_zero(truth, perfect_report) -> None:
    by_id(perfect_report, 2).update(length_m=None, fhwa_class=None, axle_count=None,
                                    axle_spacings_m=[])
    by_id(perfect_report, 5)['carriage'] = None
    score = score_report(perfect_report, truth)
    length = score['dimensions']['length_m']
    assert length['n'] == N - 1 and length['missing'] == 1
    cls = score['classification']
    assert cls['classified'] == N - 1 and cls['missing'] == 1
    assert next(r for r in cls['per_class'] if r['class'] == '5')['unclassified'] == 1
    assert next(r for r in cls['per_class'] if r['class'] == '5')['ccr'] is None
    assert score['axles']['missing'] == 1 and score['axles']['count_accuracy'] == 1.0
    assert score['axles']['spacing_error_m']['missing'] == 1
    carriage = score['carriage']
    assert carriage['vehicles'] == 1 and carriage['measured'] == 0
    assert carriage['length_m'] == {'n': 0, 'missing': 1, 'mean': None, 'mean_abs': None,
                                    'median_abs': None, 'p95_abs': None, 'max_abs': None}


def test_a_report_with_no_carriage_says_a_roadside_graph_measures_none(truth,
                                                                       perfect_report) -> None:
    # The roadside graph has no inspection node: its trucks' carriages are all null.
    summary = format_summary(score_report(perfect_report, truth))
    assert '1/1 trucks with carriage truth measured; ' in summary
    by_id(perfect_report, 5)['carriage'] = None
    summary = format_summary(score_report(perfect_report, truth))
    assert '0/1 trucks with carriage truth measured (none: a roadside graph' in summary
    assert '1 with a length, width or height over 10 cm off or missing, 1 of them not flagged' \
        in summary


def test_wrong_axle_counts_and_spacings_are_counted_apart(truth, perfect_report) -> None:
    car = by_id(perfect_report, 1)
    car.update(axle_count=3, axle_spacings_m=[1.0, 1.0])
    truck = by_id(perfect_report, 4)
    truck['axle_spacings_m'] = [s + 0.1 for s in truck['axle_spacings_m']]
    axles = score_report(perfect_report, truth)['axles']
    assert axles['count_accuracy'] == pytest.approx(5 / 6)
    assert axles['spacing_count_mismatch'] == 1
    assert axles['spacing_error_m']['max_abs'] == pytest.approx(0.1, abs=1e-6)


def test_carriage_errors_show_a_short_carriage_and_a_displaced_corner(truth,
                                                                       perfect_report) -> None:
    carriage = by_id(perfect_report, 5)['carriage']
    carriage['length_m'] -= 0.05
    carriage['rear_corner_m'][1] += 0.04
    carriage['tie_bars_x_m'] = carriage['tie_bars_x_m'][:2]
    section = score_report(perfect_report, truth)['carriage']
    assert section['length_m']['mean'] == pytest.approx(-0.05, abs=1e-6)
    assert section['rear_corner_m']['mean'] == pytest.approx(0.04, abs=1e-6)
    assert section['tie_bar_count_mismatch'] == 1 and section['tie_bars_x_m']['n'] == 0
    assert (section['over_10cm'], section['over_10cm_unflagged']) == (0, 0)


@pytest.mark.parametrize('flagged', [False, True])
def test_a_carriage_over_10_cm_off_is_counted_and_whether_it_was_flagged(
        truth, perfect_report, flagged: bool) -> None:
    carriage = by_id(perfect_report, 5)['carriage']
    carriage['width_m'] += 0.12
    carriage['needs_review'] = flagged
    section = score_report(perfect_report, truth)['carriage']
    assert (section['over_10cm'], section['over_10cm_unflagged']) == (1, int(not flagged))


def test_merged_classes_2_and_3_count_a_3_reported_as_2_as_correct(truth,
                                                                    perfect_report) -> None:
    by_id(perfect_report, 1)['fhwa_class'] = 3  # truth Class 2
    split = score_report(perfect_report, truth)['classification']
    assert next(r for r in split['per_class'] if r['class'] == '2')['ccr'] == 0.0
    merged = score_report(perfect_report, truth, ScoreConfig(merge_classes_2_3=True))
    cls = merged['classification']
    assert cls['labels'][:3] == ['1', '2+3', '4'] and len(cls['labels']) == 13
    assert cls['per_class'][1]['ccr'] == 1.0 and cls['counts'][1][1] == 1


def test_a_report_without_a_pass_time_is_an_unmatchable_false_positive(truth,
                                                                        perfect_report) -> None:
    by_id(perfect_report, 6)['t_pass'] = None
    det = score_report(perfect_report, truth)['detection']
    assert det['unmatchable'] == 1 and det['false_positives'] == 1 and det['missed'] == 1


def test_perfect_tracks_give_mota_1_and_perfect_boxes(truth, perfect_report,
                                                      make_tracks_bag) -> None:
    stages = read_recorded_stages(make_tracks_bag())
    tracking = score_report(perfect_report, truth, stages=stages)['tracking']
    mot = tracking['mot']
    assert mot['mota'] == 1.0 and mot['idf1'] == 1.0 and mot['id_switches'] == 0
    assert mot['motp_m'] == pytest.approx(0.0, abs=1e-9) and mot['frames'] == 80
    assert tracking['correct_frames']['ratio'] == 1.0
    assert tracking['boxes']['centre_m']['max_abs'] == pytest.approx(0.0, abs=1e-6)
    assert tracking['registration']['available'] is False


def test_an_id_switch_lowers_idf1_as_motmetrics_computes_it(truth, perfect_report,
                                                            make_tracks_bag) -> None:
    stages = read_recorded_stages(make_tracks_bag(switch_id_of=4))
    mot = score_report(perfect_report, truth, stages=stages)['tracking']['mot']
    assert mot['id_switches'] == 1 and mot['misses'] == 0 and mot['false_positives'] == 0
    assert mot['mota'] == pytest.approx(1.0 - 1.0 / mot['objects'])
    # Vehicle 4's 25 frames split 13 / 12 between two ids: IDF1 loses the 12.
    assert mot['idf1'] == pytest.approx(1.0 - 12 / mot['objects'])


def test_a_false_box_makes_exactly_its_frame_incorrect(truth, perfect_report,
                                                       make_tracks_bag) -> None:
    stages = read_recorded_stages(make_tracks_bag(extra_box_at_frame=40))
    tracking = score_report(perfect_report, truth, stages=stages)['tracking']
    frames = tracking['correct_frames']
    assert frames['correct'] == frames['evaluated'] - 1
    assert tracking['mot']['false_positives'] == 1


def test_a_truck_split_in_two_by_segmentation_fails_its_frames(truth, perfect_report,
                                                               tmp_path: Path) -> None:
    stages = read_recorded_stages(write_objects_bag(tmp_path / 'objects', split_id=4))
    tracking = score_report(perfect_report, truth, stages=stages)['tracking']
    frames = tracking['correct_frames']
    assert frames['detections'] == 'objects'
    assert frames['evaluated'] - frames['correct'] == truth.vehicle(4).frames_with_points(30)
    # Each half's centre lies on the truck: one is its box, the other a split, not a miss.
    assert tracking['boxes']['length_m']['max_abs'] == pytest.approx(10.5)
    assert tracking['mot'] == {'available': False,
                               'reason': 'the bag holds no TrackArray messages'}


def test_a_report_with_no_vehicles_has_recall_0_and_no_precision(truth,
                                                                 perfect_report) -> None:
    perfect_report['vehicles'] = []
    score = score_report(perfect_report, truth)
    det = score['detection']
    assert det['recall'] == 0.0 and det['precision'] is None and det['count_error'] == -N
    assert score['classification']['mean_ccr'] is None
    assert score['dimensions']['length_m']['n'] == 0


def test_vehicle_models_are_scored_against_the_true_poses(truth, perfect_report,
                                                          make_tracks_bag) -> None:
    for v in perfect_report['vehicles']:
        v['id'] += 100  # the tracks' ids
    stages = read_recorded_stages(make_tracks_bag(models=True, model_slip_m=0.2))
    registration = score_report(perfect_report, truth, stages=stages)['tracking']['registration']
    assert registration['models'] == N and registration['models_without_truth'] == 0
    assert registration['translation_m']['max_abs'] == pytest.approx(0.2, abs=1e-6)
    assert registration['translation_m']['median_abs'] == pytest.approx(0.0, abs=1e-6)
    assert registration['yaw_deg']['max_abs'] == pytest.approx(0.0, abs=1e-6)


def test_the_written_score_holds_json_markdown_and_both_pngs(truth, perfect_report,
                                                             tmp_path: Path) -> None:
    score = score_report(perfect_report, truth)
    paths = write_score(score, tmp_path / 'out')
    assert sorted(p.name for p in paths.values()) == sorted(SCORE_FILES)
    assert json.loads(paths['score.json'].read_text()) == json.loads(json.dumps(score))
    assert paths['confusion_ccr.png'].read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    markdown = score_markdown(score)
    assert '| 9 | 2 | 2 | 1.000 | 1.000 | 0.990 | 0 |' in markdown
    assert 'Tracking and stages' in format_summary(score)


def test_something_that_is_not_a_report_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(ScoreInputError, match='no such report'):
        load_report(tmp_path / 'none.json')
    (tmp_path / 'torn.json').write_text('{"vehicles": [')
    with pytest.raises(ScoreInputError, match='is not readable JSON'):
        load_report(tmp_path / 'torn.json')
    (tmp_path / 'list.json').write_text('[1, 2]')
    with pytest.raises(ScoreInputError, match='a JSON object expected, got list'):
        load_report(tmp_path / 'list.json')
    (tmp_path / 'noid.json').write_text('{"vehicles": [{"t_pass": 1.0}]}')
    with pytest.raises(ScoreInputError, match='vehicle 0 is not an object with an "id"'):
        load_report(tmp_path / 'noid.json')
