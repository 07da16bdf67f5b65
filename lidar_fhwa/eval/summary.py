"""A score for people: the printed summary, ``score.md`` and the confusion-matrix PNGs."""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

SCORE_FILES = ('score.json', 'score.md', 'confusion_ccr.png', 'confusion_precision.png')
"""What :func:`write_score` writes into its folder."""


def _fmt(value: Any, digits: int = 3) -> str:  # noqa: ANN401
    if value is None:
        return '-'
    if isinstance(value, bool):
        return 'yes' if value else 'no'
    if isinstance(value, float):
        return f'{value:.{digits}f}'
    return str(value)


def _table(head: Sequence[str], rows: Sequence[Sequence[Any]], *, markdown: bool) -> list[str]:
    cells = [[_fmt(c) for c in row] for row in rows]
    if markdown:  # a bare | would end the cell
        head = [h.replace('|', '\\|') for h in head]
        cells = [[c.replace('|', '\\|') for c in row] for row in cells]
        lines = ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
        return lines + ['| ' + ' | '.join(r) + ' |' for r in cells]
    widths = [max([len(h)] + [len(r[i]) for r in cells]) for i, h in enumerate(head)]
    lines = ['  '.join(h.rjust(w) for h, w in zip(head, widths, strict=True))]
    return lines + ['  '.join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in cells]


def _pretty(name: str) -> str:
    """'floor_height_m' -> 'floor height [m]'."""
    for suffix, unit in (('_mps', 'm/s'), ('_m', 'm'), ('_deg', 'deg'), ('_s', 's')):
        if name.endswith(suffix):
            return f"{name[:-len(suffix)].replace('_', ' ')} [{unit}]"
    return name.replace('_', ' ')


def _stats_rows(named: Mapping[str, Mapping[str, Any]]) -> list[list[Any]]:
    return [[_pretty(name), s['n'], s['missing'], s['mean'], s['mean_abs'], s['median_abs'],
             s['p95_abs']] for name, s in named.items()]


STATS_HEAD = ('error', 'n', 'missing', 'mean', 'mean |e|', 'median |e|', 'p95 |e|')


def _sections(score: Mapping[str, Any], *, markdown: bool) -> list[tuple[str, list[str]]]:
    """(title, lines) of each part of the summary."""
    det = score['detection']
    cls = score['classification']
    sections: list[tuple[str, list[str]]] = []
    sections.append(('Detection', _table(
        ('expected', 'reported', 'hits', 'missed', 'false pos.', "don't care", 'recall',
         'precision', 'count error'),
        [[det['expected'], det['reported'], det['hits'], det['missed'], det['false_positives'],
          det['dont_care_matched'], det['recall'], det['precision'], det['count_error']]],
        markdown=markdown)))

    rows = [[c['class'], c['truth'], c['reported'], c['ccr'], c['precision'], c['paper_ccr'],
             c['unclassified']] for c in cls['per_class'] if c['truth'] or c['reported']
            or c['paper_ccr'] is not None or c['unclassified']]
    rows.append(['mean', cls['classified'], '', cls['mean_ccr'], '', cls['paper']['mean_ccr'],
                 cls['missing']])
    lines = _table(('class', 'truth', 'reported', 'CCR', 'precision', 'paper CCR',
                    'unclassified'), rows, markdown=markdown)
    lines.append('')
    lines.append(f"accuracy {_fmt(cls['accuracy'])}; paper: mean CCR "
                 f"{cls['paper']['mean_ccr']:.2f}, single-frame random forest "
                 f"{cls['paper']['single_frame_rf_mean_ccr']:.2f}"
                 + ('; Classes 2 and 3 merged' if cls['merged_2_3'] else ''))
    sections.append(('FHWA-CA classes (CCR = recall, rows of the confusion matrix)', lines))

    axles = score['axles']
    errors = {'pass_time_s': det['pass_time_error_s'], 'lateral_m': det['lateral_error_m'],
              **score['dimensions'], 'axle_spacing_m': axles['spacing_error_m']}
    lines = _table(STATS_HEAD, _stats_rows(errors), markdown=markdown)
    lines.append('')
    lines.append(f"axle count accuracy {_fmt(axles['count_accuracy'])} "
                 f"({axles['correct']}/{axles['compared']}, {axles['missing']} missing); "
                 f"{axles['spacing_count_mismatch']} with a different number of spacings")
    sections.append(('Errors (reported - truth, matched vehicles)', lines))

    car = score['carriage']
    if car['available']:
        named = {k: car[k] for k in ('length_m', 'width_m', 'height_m', 'floor_height_m',
                                     'tie_bars_x_m', 'rear_corner_m')}
        lines = _table(STATS_HEAD, _stats_rows(named), markdown=markdown)
        # None measured: most often a roadside graph, which has no inspection node.
        none = ' (none: a roadside graph measures no carriage)' if not car['measured'] else ''
        lines += ['', f"{car['measured']}/{car['vehicles']} trucks with carriage truth measured"
                  f"{none}; "
                  f"{car['tie_bar_count_mismatch']} with a different number of tie bars; "
                  f"{car['over_10cm']} with a length, width or height over 10 cm off or "
                  f"missing, {car['over_10cm_unflagged']} of them not flagged for review; "
                  'rear corner: distance [m]']
    else:
        lines = [f"not available: {car['reason']}"]
    sections.append(('Carriage', lines))

    sections.append(('Tracking and stages', _tracking_lines(score['tracking'],
                                                            markdown=markdown)))
    return sections


def _tracking_lines(tracking: Mapping[str, Any], *, markdown: bool) -> list[str]:
    if not tracking['available']:
        return [f"not available: {tracking['reason']}"]
    lines: list[str] = []
    mot = tracking['mot']
    if mot['available']:
        lines += _table(('MOTA', 'MOTP [m]', 'IDF1', 'ID switches', 'misses', 'false pos.',
                         'objects', 'frames'),
                        [[mot['mota'], mot['motp_m'], mot['idf1'], mot['id_switches'],
                          mot['misses'], mot['false_positives'], mot['objects'],
                          mot['frames']]], markdown=markdown)
    else:
        lines.append(f"MOT: not available: {mot['reason']}")
    correct = tracking['correct_frames']
    boxes = tracking['boxes']
    lines.append('')
    if correct['available']:
        lines.append(f"correct frames ({correct['detections']}): {_fmt(correct['ratio'])} "
                     f"({correct['correct']}/{correct['evaluated']})")
        lines.append('')
        named = {k: boxes[k] for k in ('centre_m', 'length_m', 'width_m', 'heading_deg')}
        lines += _table(('box ' + STATS_HEAD[0], *STATS_HEAD[1:]), _stats_rows(named),
                        markdown=markdown)
    else:
        lines.append(f"correct frames and boxes: not available: {correct['reason']}")
    reg = tracking['registration']
    lines.append('')
    if reg['available']:
        lines += _table(STATS_HEAD, _stats_rows({'registration_translation_m':
                                                 reg['translation_m'],
                                                 'registration_yaw_deg': reg['yaw_deg']}),
                        markdown=markdown)
        lines += ['', f"{reg['models']} vehicle models, {reg['models_without_truth']} without "
                  f"matched truth; errors relative to the {reg['reference']}"]
    else:
        lines.append(f"registration: not available: {reg['reason']}")
    return lines


def _report_name(score: Mapping[str, Any]) -> str:
    inputs = score['inputs']
    return str(inputs.get('report') or inputs.get('report_source') or 'the report')


def format_summary(score: Mapping[str, Any]) -> str:
    """The table ``lidar-fhwa score`` prints."""
    lines = [f"score of {_report_name(score)} "
             f"against {score['inputs']['truth']}: {score['truth']['frames']} frames, "
             f"{score['truth']['expected']} expected vehicles, "
             f"{score['truth']['dont_care']} don't care"]
    for title, body in _sections(score, markdown=False):
        lines += ['', f'{title}:', *body]
    return '\n'.join(lines)


def score_markdown(score: Mapping[str, Any]) -> str:
    """``score.md``: the summary as markdown tables, plus the confusion counts."""
    lines = ['# Score', '', f"Report: `{_report_name(score)}`; truth: "
             f"`{score['inputs']['truth']}`; tracks: `{score['inputs']['tracks']}`.", '',
             f"{score['truth']['frames']} frames, {score['truth']['vehicles']} truth vehicles: "
             f"{score['truth']['expected']} expected, {score['truth']['dont_care']} don't care.",
             '']
    for title, body in _sections(score, markdown=True):
        lines += [f'## {title}', '', *body, '']
    cls = score['classification']
    lines += ['## Confusion matrix (counts; rows = truth, columns = reported)', '']
    lines += _table(('truth \\ reported', *cls['labels']),
                    [[label, *row] for label, row in zip(cls['labels'], cls['counts'],
                                                         strict=True)], markdown=True)
    lines += ['', '![CCR](confusion_ccr.png) ![precision](confusion_precision.png)', '']
    return '\n'.join(lines)


def plot_confusion(classification: Mapping[str, Any], path: Path, *, by: str) -> None:
    """A confusion matrix PNG, normalised by rows (``by='rows'``: CCR) or columns (precision).

    Cells show the fraction and, below it, the count; rows (or columns) with no vehicles are
    grey, so an absent class reads as absent rather than as 0 %.
    """
    import matplotlib

    matplotlib.use('Agg')  # no display: files only
    import matplotlib.pyplot as plt

    labels = classification['labels']
    counts = np.array(classification['counts'], dtype=np.int64)
    key = 'row_normalised' if by == 'rows' else 'column_normalised'
    values = np.array([[np.nan if v is None else v for v in row]
                       for row in classification[key]], dtype=np.float64)
    n = len(labels)
    figure, axes = plt.subplots(figsize=(0.62 * n + 2.2, 0.62 * n + 1.6), dpi=120)
    axes.set_facecolor('#e6e6e6')
    image = axes.imshow(np.ma.masked_invalid(values), cmap='Blues', vmin=0.0, vmax=1.0)
    for i in range(n):
        for j in range(n):
            if counts[i, j] == 0:
                continue
            v = values[i, j]
            colour = 'white' if v > 0.6 else 'black'
            axes.text(j, i - 0.12, f'{v:.2f}', ha='center', va='center', fontsize=8,
                      color=colour, fontweight='bold' if i == j else 'normal')
            axes.text(j, i + 0.25, f'{counts[i, j]}', ha='center', va='center', fontsize=7,
                      color=colour)
    # The normalising sums go beside the labels: a 1.00 of one vehicle is not one of 500.
    rows, cols = counts.sum(axis=1), counts.sum(axis=0)
    axes.set_xticks(range(n), [f'{x}\nn={cols[i]}' if by == 'columns' else x
                               for i, x in enumerate(labels)], fontsize=8)
    axes.set_yticks(range(n), [f'{y} (n={rows[i]})' if by == 'rows' else y
                               for i, y in enumerate(labels)], fontsize=8)
    axes.set_xlabel('reported class')
    axes.set_ylabel('true class')
    axes.set_xticks(np.arange(-0.5, n, 1), minor=True)
    axes.set_yticks(np.arange(-0.5, n, 1), minor=True)
    axes.grid(which='minor', color='white', linewidth=1.0)
    axes.tick_params(which='minor', length=0)
    if by == 'rows':
        mean = classification['mean_ccr']
        title = (f"FHWA-CA confusion, normalised by rows (CCR)\nmean CCR "
                 f"{'-' if mean is None else f'{mean:.2f}'} "
                 f"(paper {classification['paper']['mean_ccr']:.2f})")
    else:
        title = 'FHWA-CA confusion, normalised by columns (precision)'
    axes.set_title(title, fontsize=10)
    figure.colorbar(image, ax=axes, fraction=0.046, pad=0.04)
    figure.tight_layout()
    figure.savefig(path)
    plt.close(figure)


def write_score(score: Mapping[str, Any], out: Path) -> dict[str, Path]:
    """Write ``score.json``, ``score.md`` and both confusion PNGs into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    paths = {name: out / name for name in SCORE_FILES}
    partial = paths['score.json'].with_name('score.json.partial')
    partial.write_text(json.dumps(score, indent=1, allow_nan=False) + '\n', encoding='utf-8')
    os.replace(partial, paths['score.json'])  # a reader never sees half a score
    paths['score.md'].write_text(score_markdown(score), encoding='utf-8')
    plot_confusion(score['classification'], paths['confusion_ccr.png'], by='rows')
    plot_confusion(score['classification'], paths['confusion_precision.png'], by='columns')
    return paths
