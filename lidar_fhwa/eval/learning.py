"""Training and evaluation data: a `simulate-dataset` folder turned into one row per vehicle.

Each pass is reconstructed as the graph would (the tracker's speed 1 % off), its lower profile
taken and its axles read; the rows are kept in ``DIR/models.npz`` beside the passes, so that
training both feature sets, or training again, does not rebuild a model, and passes added
later are built alone. A pass whose model
could not be built stays in the table, marked failed, so that evaluation counts it as a
vehicle without a class rather than dropping it. A table built by other reconstruction,
profile or axle code (`ROW_CODE`) is built again: its axles, read by another reader, would
be scored as this one's.
"""

from __future__ import annotations

import hashlib
import json
import sys
import zipfile
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path

import numpy as np
import numpy.typing as npt

from lidar_fhwa.core.axles import Axles
from lidar_fhwa.core.bagging import BaggingClassifier, BaggingConfig, train_bagging
from lidar_fhwa.core.class_rules import RuleTable, VehicleMeasures
from lidar_fhwa.core.classification import (
    CLASS_UNKNOWN,
    ClassificationConfig,
    VehicleClass,
    fuse,
)
from lidar_fhwa.core.features import SPACINGS, vehicle_features
from lidar_fhwa.core.reconstruction import VehicleModel
from lidar_fhwa.eval.errors import EvalError
from lidar_fhwa.eval.score import classification_summary
from lidar_fhwa.sim.dataset import DATASET_FILE

TABLE_FILE = 'models.npz'
TABLE_VERSION = 'lidar_fhwa.model_table/1'
ROW_CODE = ('reconstruction', 'registration', 'profile', 'axles')
"""The core modules whose code a row comes from; a digest of their source is kept in the
table."""
SPEED_ERROR = 0.01
"""The tracker's speed error the passes are reconstructed with (issue 4's measured 1 %)."""
PROFILE_SAMPLES = 200


@dataclass(frozen=True)
class ModelTable:
    """One row per pass of a dataset, in index order.

    Attributes:
        index: (N,) pass index.
        fhwa_class: (N,) true class.
        template: (N,) template name.
        built: (N,) a model, profile and axles came out.
        profile: (N, 200) lower-profile values (0 where not built).
        size_m: (N, 3) length, width, height [m].
        lead_height_m: (N,) height ahead of the second axle [m].
        axle_count: (N,) axles read.
        spacings_m: (N, 8) axle spacings front to rear, 0 past the last [m].
        true_axle_count: (N,) the simulator's axle count.

    """

    index: npt.NDArray[np.int64]
    fhwa_class: npt.NDArray[np.int64]
    template: npt.NDArray[np.str_]
    built: npt.NDArray[np.bool_]
    profile: npt.NDArray[np.float32]
    size_m: npt.NDArray[np.float32]
    lead_height_m: npt.NDArray[np.float32]
    axle_count: npt.NDArray[np.int64]
    spacings_m: npt.NDArray[np.float32]
    true_axle_count: npt.NDArray[np.int64]

    def features(self, feature_set: str) -> npt.NDArray[np.float32]:
        """(N, F) features of every row (zeros for the rows not built)."""
        return np.stack([vehicle_features(
            self.profile[k], list(self.spacings_m[k, :max(self.axle_count[k] - 1, 0)]),
            axle_count=int(self.axle_count[k]), length_m=float(self.size_m[k, 0]),
            width_m=float(self.size_m[k, 1]), height_m=float(self.size_m[k, 2]),
            feature_set=feature_set) for k in range(len(self.index))])


def empty_row(index: int, fhwa_class: int, template: str, true_axle_count: int) -> dict:
    """A table row of a vehicle whose model is not (yet) built."""
    return {'index': index, 'fhwa_class': fhwa_class, 'template': template,
            'true_axle_count': true_axle_count, 'built': False,
            'profile': np.zeros(PROFILE_SAMPLES, np.float32), 'size_m': np.zeros(3, np.float32),
            'lead_height_m': 0.0, 'axle_count': 0, 'spacings_m': np.zeros(SPACINGS, np.float32)}


def model_row(model: VehicleModel, row: dict) -> dict:
    """``row`` filled from a model: its lower profile, axles and size; unbuilt if the model
    is too sparse for them."""
    from lidar_fhwa.core.axles import detect_axles, near_side  # noqa: PLC0415
    from lidar_fhwa.core.classification import measures_of  # noqa: PLC0415
    from lidar_fhwa.core.errors import CoreError  # noqa: PLC0415
    from lidar_fhwa.core.profile import lower_profile  # noqa: PLC0415

    try:
        profile = lower_profile(model.points)
        axles = detect_axles(model.points, near=near_side(model.lateral_offset_m,
                                                          model.direction))
    except CoreError:
        return row
    spacings = np.zeros(SPACINGS, np.float32)
    kept = np.asarray(axles.spacings_m[:SPACINGS], np.float32)
    spacings[:len(kept)] = kept
    return {**row, 'built': True, 'profile': profile.values.astype(np.float32),
            'size_m': np.array([model.length_m, model.width_m, model.height_m], np.float32),
            'lead_height_m': measures_of(model, axles).lead_height_m,
            'axle_count': axles.count, 'spacings_m': spacings}


def _row(path: str) -> dict:
    """One pass through reconstruction, profile and axles (in a worker process)."""
    from lidar_fhwa.core.errors import CoreError  # noqa: PLC0415
    from lidar_fhwa.core.reconstruction import VehiclePass, reconstruct  # noqa: PLC0415
    from lidar_fhwa.sim.dataset import load_pass  # noqa: PLC0415

    simulated = load_pass(path)
    truth = simulated.truth
    row = empty_row(truth.index, truth.fhwa_class, truth.template_name,
                    len(truth.axle_positions_m))
    speed = truth.direction * truth.speed_mps * (1 + SPEED_ERROR)
    try:
        model = reconstruct(VehiclePass(truth.index, tuple(simulated.frames), (speed, 0.0), 0,
                                        truth.direction, truth.lateral_m))
    except CoreError:
        return row
    return model_row(model, row)


def table_of_rows(rows: list[dict]) -> ModelTable:
    """A table of rows in index order."""
    rows = sorted(rows, key=lambda r: int(r['index']))
    return ModelTable(**{key: np.array([r[key] for r in rows]) for key in rows[0]})


def build_model_table(dataset: str | Path, *, workers: int = 1,
                      progress: bool = False) -> ModelTable:
    """The dataset's table, kept in ``DIR/models.npz``: only passes it lacks are built.

    Raises:
        EvalError: If the folder holds no passes, or its table cannot be read.

    """
    folder = Path(dataset)
    paths = {int(p.stem): str(p) for p in (folder / 'passes').glob('[0-9]*.npz')
             if not p.name.endswith('.partial.npz')}
    if not paths:
        msg = f'{folder} holds no passes (make them with ./lidar-fhwa simulate-dataset)'
        raise EvalError(msg)
    cached = folder / TABLE_FILE
    code = row_code_digest()
    rows: list[dict] = []
    if cached.exists() and table_code(cached) != code:
        if progress:
            print(f'{cached} was built by other reconstruction, profile or axle code: '
                  f'its models are built again', file=sys.stderr)
    elif cached.exists():
        table = read_model_table(cached)
        rows = [{key: getattr(table, key)[k] for key in ModelTable.__dataclass_fields__}
                for k in range(len(table.index)) if int(table.index[k]) in paths]
    done = {int(r['index']) for r in rows}
    todo = [path for index, path in sorted(paths.items()) if index not in done]
    if todo:
        from tqdm import tqdm  # noqa: PLC0415

        with tqdm(total=len(todo), desc='models', unit='pass', disable=not progress) as bar:
            for row in _rows(todo, workers):
                rows.append(row)
                bar.update()
    table = table_of_rows(rows)
    if todo:
        _write(table, cached, code)
    return table


def row_code_digest() -> str:
    """A digest of the source of the core modules a row comes from (`ROW_CODE`)."""
    core = Path(__file__).resolve().parents[1] / 'core'
    digest = hashlib.sha256()
    for name in ROW_CODE:
        digest.update((core / f'{name}.py').read_bytes())
    return digest.hexdigest()


def _rows(paths: list[str], workers: int) -> Iterator[dict]:
    if workers <= 1:
        yield from map(_row, paths)
        return
    with ProcessPoolExecutor(workers, mp_context=get_context('spawn')) as pool:
        yield from pool.map(_row, paths, chunksize=2)


def _write(table: ModelTable, path: Path, code: str) -> None:
    partial = path.with_name(path.name + '.partial.npz')
    np.savez_compressed(partial, version=TABLE_VERSION, code=code, **table.__dict__)
    partial.replace(path)


def table_code(path: str | Path) -> str:
    """The `row_code_digest` of the code that built a table; "" for a table from before
    digests were kept.

    Raises:
        EvalError: If the file cannot be read.

    """
    try:
        with np.load(path, allow_pickle=False) as data:
            return str(data['code']) if 'code' in data.files else ''
    except _UNREADABLE as error:
        raise _unreadable(path, error) from error


def read_model_table(path: str | Path) -> ModelTable:
    """Read a table `build_model_table` wrote.

    Raises:
        EvalError: If the file is missing, of another version or malformed.

    """
    try:
        with np.load(path, allow_pickle=False) as data:
            if str(data['version']) != TABLE_VERSION:
                msg = f'{path}: table version {str(data["version"])!r}, not {TABLE_VERSION}'
                raise EvalError(msg)
            return ModelTable(**{key: data[key] for key in ModelTable.__dataclass_fields__})
    except _UNREADABLE as error:
        raise _unreadable(path, error) from error


_UNREADABLE = (OSError, KeyError, ValueError, zipfile.BadZipFile)
"""What numpy raises on a damaged or foreign table (a cut zip: BadZipFile)."""


def _unreadable(path: str | Path, error: Exception) -> EvalError:
    return EvalError(f'cannot read the model table {path} (remove it to build it again): '
                     f'{error}')


def dataset_recipe(dataset: str | Path) -> dict:
    """The simulate-dataset recipe of a folder, for the classifier's metadata."""
    path = Path(dataset) / DATASET_FILE
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as error:
        msg = f'cannot read the dataset recipe {path}: {error}'
        raise EvalError(msg) from error


def train_classifier(table: ModelTable, *, feature_set: str, config: BaggingConfig,
                     seed: int, recipe: dict, progress: bool = False) -> BaggingClassifier:
    """The bagging DNN on the table's built rows.

    Raises:
        EvalError: If fewer than two rows were built.

    """
    from tqdm import tqdm  # noqa: PLC0415

    rows = np.flatnonzero(table.built)
    if len(rows) < 2:
        msg = f'only {len(rows)} of {len(table.index)} passes became models: nothing to train on'
        raise EvalError(msg)
    features = table.features(feature_set)[rows]
    with tqdm(total=config.members, desc='members', unit='net', disable=not progress) as bar:
        return train_bagging(features, table.fhwa_class[rows], feature_set=feature_set,
                             config=config, seed=seed, recipe=recipe,
                             progress=lambda _: bar.update())


def rule_classes(table: ModelTable, rules: RuleTable) -> list[int | None]:
    """The rule table's class of every row (None where not built or no rule matched)."""
    classes: list[int | None] = []
    for k in range(len(table.index)):
        rule = rules.classify(_measures(table, k)) if table.built[k] else None
        classes.append(None if rule is None else rule.fhwa_class)
    return classes


def _measures(table: ModelTable, k: int) -> VehicleMeasures:
    """Row k's size and axles, as the rules read them."""
    return VehicleMeasures(_axles(table, k), *(float(v) for v in table.size_m[k]),
                           lead_height_m=float(table.lead_height_m[k]))


def _axles(table: ModelTable, k: int) -> Axles:
    """Row k's axles as read, from its spacings (the first at x = 0)."""
    count = int(table.axle_count[k])
    spacings = table.spacings_m[k, :max(count - 1, 0)].astype(np.float64)
    return Axles(tuple(np.concatenate([[0.0], -np.cumsum(spacings)])[:count]),
                 (False,) * count)


def dnn_classes(table: ModelTable, classifier: BaggingClassifier) -> list[int | None]:
    """The classifier's class of every row (None where not built)."""
    scores = classifier.scores(table.features(classifier.feature_set))
    best = np.asarray(classifier.classes)[scores.argmax(axis=1)]
    return [int(c) if built else None for c, built in zip(best, table.built, strict=True)]


def evaluation(table: ModelTable, predictions: dict[str, list[int | None]],
               merge: bool = False) -> dict:
    """Per method: the classification summary (`classification_summary`)."""
    truth = [int(c) for c in table.fhwa_class]
    return {name: classification_summary(list(zip(classes, truth, strict=True)), merge)
            for name, classes in predictions.items()}


def axle_count_accuracy(table: ModelTable, *, trucks_only: bool) -> float | None:
    """Share of rows whose axle count is the true one (Classes 5-14 only, if asked), over
    the rows whose true count is known (a labels file may leave it out: -1)."""
    rows = (table.true_axle_count >= 0) & (table.fhwa_class >= (5 if trucks_only else 1))
    return float(np.mean(table.axle_count[rows] == table.true_axle_count[rows])) if rows.any() \
        else None


def write_evaluation(results: dict, out: str | Path, *, notes: list[str]) -> list[Path]:
    """``evaluation.json``, ``evaluation.md`` (per-class CCR and precision of every method
    beside the paper's) and two confusion PNGs per method into ``out``."""
    from lidar_fhwa.eval.summary import plot_confusion  # noqa: PLC0415

    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    written = [folder / 'evaluation.json', folder / 'evaluation.md']
    written[0].write_text(json.dumps({'methods': results, 'notes': notes}, indent=1,
                                     allow_nan=False) + '\n', encoding='utf-8')
    written[1].write_text(evaluation_markdown(results, notes), encoding='utf-8')
    for name, summary in results.items():
        for by, what in (('rows', 'ccr'), ('columns', 'precision')):
            path = folder / f'confusion_{name}_{what}.png'
            plot_confusion(summary, path, by=by)
            written.append(path)
    return written


def evaluation_markdown(results: dict, notes: list[str]) -> str:
    """A table per class: each method's CCR and precision, and the paper's CCR.

    The CCR here counts a vehicle left without a class as misclassified (the confusion
    matrices leave it out, as ``score`` does), so that a method cannot gain by abstaining.
    """
    names = list(results)
    first = results[names[0]]
    head = ['class', 'vehicles', *(f'{n} CCR / precision' for n in names), 'paper CCR']
    lines = ['# Evaluation', '', *notes, '',
             'CCR: correct over all vehicles of the class, those left without a class '
             'counted wrong.', '', '| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]

    def cell(value: float | None) -> str:
        return '-' if value is None else f'{value:.2f}'

    ccrs: dict[str, list[float]] = {n: [] for n in names}
    for k, row in enumerate(first['per_class']):
        vehicles = row['truth'] + row['unclassified']
        if not vehicles:
            continue
        methods = []
        for n in names:
            mine = results[n]['per_class'][k]
            ccr = mine['correct'] / vehicles
            ccrs[n].append(ccr)
            methods.append(f"{ccr:.2f} / {cell(mine['precision'])}")
        lines.append(f"| {row['class']} | {vehicles} | {' | '.join(methods)} | "
                     f"{cell(row['paper_ccr'])} |")
    means = [f"{np.mean(ccrs[n]):.2f} ({results[n]['missing']} without a class)"
             for n in names]
    lines.append(f"| mean | | {' | '.join(means)} | {first['paper']['mean_ccr']:.2f} |")
    lines += ['', *(f'![{n}](confusion_{n}_ccr.png)' for n in names), '']
    return '\n'.join(lines)


def mean_ccr_all(summary: dict) -> float:
    """Mean over the classes present of correct / vehicles, the unclassified counted wrong."""
    rows = [r for r in summary['per_class'] if r['truth'] + r['unclassified']]
    return float(np.mean([r['correct'] / (r['truth'] + r['unclassified']) for r in rows]))


def fused_classes(table: ModelTable, rules: RuleTable, classifier: BaggingClassifier,
                  config: ClassificationConfig) -> list[int | None]:
    """The classification node's class of every row: the DNN fused with the rules."""
    features = table.features(classifier.feature_set)
    scores = classifier.scores(features)
    outside = classifier.out_of_domain(features, config.max_feature_z)
    classes: list[int | None] = []
    for k, by_rules in enumerate(rule_classes(table, rules)):
        if not table.built[k]:
            classes.append(None)
            continue
        fhwa_class = by_rules or CLASS_UNKNOWN
        result = VehicleClass(fhwa_class, (0.0,) * 14, 'rules', '', _axles(table, k))
        fused = fuse(result, _measures(table, k), scores[k], classifier.classes,
                     bool(outside[k]), rules, config)
        classes.append(fused.fhwa_class or None)
    return classes
