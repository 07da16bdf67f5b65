"""Training and scoring the object-type PointNet on simulated one-frame samples.

The test samples come from a seed the training never used (:data:`TEST_SEED_OFFSET` above
the training seed), so no template draw, pose or point is shared.
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import numpy as np
import numpy.typing as npt

from lidar_fhwa.core.object_type import (
    OBJECT_TYPES,
    VEHICLE_TYPE,
    ObjectTypeClassifier,
    ObjectTypeConfig,
    PointNetConfig,
    train_object_type,
)
from lidar_fhwa.eval.metrics import column_normalised, confusion_matrix, row_normalised
from lidar_fhwa.sim.road_users import ObjectSampleConfig, object_samples

TEST_SEED_OFFSET = 10_000


def sample_set(per_type: int, seed: int, *, progress: bool = False
               ) -> tuple[list[npt.NDArray[np.float64]], list[str]]:
    """``per_type`` simulated one-frame samples of each object type: clouds and labels."""
    from tqdm import tqdm  # noqa: PLC0415

    clouds, labels = [], []
    samples = object_samples(per_type, seed)
    for kind, points in tqdm(samples, total=per_type * len(OBJECT_TYPES), desc='samples',
                             unit='obj', disable=not progress):
        clouds.append(points)
        labels.append(kind)
    return clouds, labels


def train_on_simulated(per_type: int, *, seed: int, config: PointNetConfig,
                       command: str, progress: bool = False) -> ObjectTypeClassifier:
    """Simulate the training samples and train on them, the recipe stored with the weights."""
    from tqdm import tqdm  # noqa: PLC0415

    clouds, labels = sample_set(per_type, seed, progress=progress)
    recipe = {'samples_per_type': per_type, 'seed': seed, 'command': command,
              'samples': asdict(ObjectSampleConfig())}
    with tqdm(total=config.epochs, desc='epochs', unit='epoch', disable=not progress) as bar:
        def step(_: int, loss: float) -> None:
            bar.set_postfix(loss=f'{loss:.3f}')
            bar.update()

        return train_object_type(clouds, labels, config=config, seed=seed, recipe=recipe,
                                 progress=step)


def _per_type(values: npt.NDArray[np.float64]) -> dict[str, float | None]:
    """None where a type has no samples (or no predictions): JSON has no NaN."""
    return {t: None if np.isnan(v) else float(v) for t, v in zip(OBJECT_TYPES, values,
                                                                  strict=True)}


def object_type_evaluation(classifier: ObjectTypeClassifier,
                           clouds: list[npt.NDArray[np.float64]], labels: list[str],
                           config: ObjectTypeConfig = ObjectTypeConfig()) -> dict:  # noqa: B008
    """One-frame scores against the labels: the confusion matrix (rows truth), CCR and
    precision per type, and what the vehicle filter would do at ``min_non_vehicle_score``
    (a track averages several frames, so this is its worst case)."""
    scores = classifier.scores(clouds)
    truth = np.array([OBJECT_TYPES.index(t) for t in labels])
    predicted = scores.argmax(axis=1)
    counts = confusion_matrix(truth, predicted, len(OBJECT_TYPES))
    dropped = 1.0 - scores[:, OBJECT_TYPES.index(VEHICLE_TYPE)] >= config.min_non_vehicle_score
    vehicle = truth == OBJECT_TYPES.index(VEHICLE_TYPE)
    return {
        'types': list(OBJECT_TYPES),
        'counts': counts.tolist(),
        'ccr': _per_type(np.diag(row_normalised(counts))),
        'precision': _per_type(np.diag(column_normalised(counts))),
        'accuracy': float(np.mean(predicted == truth)),
        'min_non_vehicle_score': config.min_non_vehicle_score,
        'vehicles_dropped': int((dropped & vehicle).sum()),
        'vehicles': int(vehicle.sum()),
        'non_vehicles_kept': int((~dropped & ~vehicle).sum()),
        'non_vehicles': int((~vehicle).sum()),
    }


def _fmt(value: float | None) -> str:
    return '-' if value is None else f'{value:.3f}'


def evaluation_markdown(result: dict) -> str:
    """The confusion matrix and the filter's two errors as markdown."""
    head = '| truth \\ predicted | ' + ' | '.join(result['types']) + ' | CCR |'
    lines = [head, '|' + '---|' * (len(result['types']) + 2)]
    for name, row in zip(result['types'], result['counts'], strict=True):
        lines.append(f'| {name} | ' + ' | '.join(str(v) for v in row)
                     + f' | {_fmt(result["ccr"][name])} |')
    lines.append('| precision | ' + ' | '.join(_fmt(result['precision'][t])
                                             for t in result['types']) + ' | |')
    lines += ['', f'Accuracy {result["accuracy"]:.3f}. At a non-vehicle score of '
              f'{result["min_non_vehicle_score"]} one frame alone would drop '
              f'{result["vehicles_dropped"]} of {result["vehicles"]} vehicles and keep '
              f'{result["non_vehicles_kept"]} of {result["non_vehicles"]} non-vehicles.']
    return '\n'.join(lines) + '\n'


def write_object_type_evaluation(result: dict, out: str | Path) -> list[Path]:
    """``object_type.json``, ``object_type.md`` and ``confusion_object_type.png`` (rows
    normalised: CCR) into ``out``."""
    import matplotlib  # noqa: PLC0415

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt  # noqa: PLC0415

    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    written = [folder / 'object_type.json', folder / 'object_type.md',
               folder / 'confusion_object_type.png']
    written[0].write_text(json.dumps(result, indent=1) + '\n', encoding='utf-8')
    written[1].write_text(evaluation_markdown(result), encoding='utf-8')
    ccr = row_normalised(np.asarray(result['counts']))
    fig, ax = plt.subplots(figsize=(4.6, 4))
    ax.imshow(ccr, cmap='Blues', vmin=0, vmax=1)
    types = result['types']
    ax.set_xticks(range(len(types)), types)
    ax.set_yticks(range(len(types)), types)
    for (i, j), value in np.ndenumerate(ccr):
        ax.text(j, i, f'{value:.2f}', ha='center', va='center',
                color='white' if value > 0.5 else 'black')
    ax.set_xlabel('predicted')
    ax.set_ylabel('truth')
    ax.set_title(f'object type, rows = CCR (accuracy {result["accuracy"]:.3f})')
    fig.tight_layout()
    fig.savefig(written[2], dpi=100)
    plt.close(fig)
    return written
