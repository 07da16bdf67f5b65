"""`lidar-fhwa train` and `evaluate` on a small simulated dataset: a classifier file of the
recorded recipe, confusion matrices and per-class tables beside the rules'."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pytest

from lidar_fhwa.core.bagging import BaggingClassifier
from lidar_fhwa.eval.errors import EvalError
from lidar_fhwa.eval.learning import (
    build_model_table,
    read_model_table,
    row_code_digest,
    table_code,
)
from lidar_fhwa.sim.dataset import DatasetConfig, make_dataset

if TYPE_CHECKING:
    from conftest import DemoRun  # test/conftest.py

PNG_MAGIC = b'\x89PNG\r\n\x1a\n'


@pytest.fixture(scope='module')
def dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    # Classes 2, 5 and 9 twice each: a car, a box truck, a tractor-trailer.
    folder = tmp_path_factory.mktemp('learning') / 'dataset'
    make_dataset(folder, DatasetConfig(passes=6, classes=(2, 5, 9)), seed=4)
    return folder


def test_the_model_table_holds_every_pass_and_is_built_once(dataset: Path) -> None:
    table = build_model_table(dataset)
    assert table.fhwa_class.tolist() == [2, 5, 9, 2, 5, 9]
    assert table.built.all() and table.profile.shape == (6, 200)
    assert (table.axle_count == table.true_axle_count).mean() >= 5 / 6
    stamp = (dataset / 'models.npz').stat().st_mtime_ns
    again = build_model_table(dataset)
    assert (dataset / 'models.npz').stat().st_mtime_ns == stamp
    np.testing.assert_array_equal(again.profile, table.profile)


def test_a_table_built_by_other_axle_code_is_built_again(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    folder = tmp_path / 'dataset'
    make_dataset(folder, DatasetConfig(passes=1, classes=(2,)), seed=4)
    table = build_model_table(folder)
    assert table_code(folder / 'models.npz') == row_code_digest()
    # The table as another axle reader left it: its digest, and an axle count of its own.
    with np.load(folder / 'models.npz') as data:
        fields = dict(data)
    fields.update(code='another reader', axle_count=table.axle_count + 2)
    np.savez_compressed(folder / 'models.npz', **fields)
    again = build_model_table(folder, progress=True)
    assert again.axle_count.tolist() == table.axle_count.tolist()
    assert 'built by other reconstruction, profile or axle code' in capsys.readouterr().err
    assert table_code(folder / 'models.npz') == row_code_digest()


@pytest.mark.parametrize('content', [b'PK\x03\x04' + b'cut short' * 10, b'not a table'])
def test_a_damaged_table_is_one_clear_error_naming_it(tmp_path: Path, content: bytes) -> None:
    path = tmp_path / 'models.npz'
    path.write_bytes(content)
    for read in (table_code, read_model_table):
        with pytest.raises(EvalError, match=r'models\.npz \(remove it to build it again\)'):
            read(path)


def test_train_writes_a_small_classifier_that_evaluate_scores_beside_the_rules(
        run_cli, dataset: Path, tmp_path: Path) -> None:
    model = tmp_path / 'bag.safetensors'
    done = run_cli('train', '--dataset', str(dataset), '-o', str(model), '--epochs', '5',
                   timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    assert '6 passes; 6 of 6 became models; classes [2, 5, 9]' in done.stdout
    assert model.stat().st_size < 25e6
    classifier = BaggingClassifier.load(model)
    assert classifier.feature_set == 'lower_profile_size_axles/1'
    assert classifier.recipe['dataset']['seed'] == 4 and 'train --dataset' in (
        classifier.recipe['command'])
    out = tmp_path / 'evaluation'
    done = run_cli('evaluate', '--dataset', str(dataset), '--model', str(model), '--out',
                   str(out), '--baseline-train', str(dataset), timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    assert 'rules: mean CCR' in done.stdout and 'bag: mean CCR' in done.stdout
    assert 'single_frame_rf: mean CCR' in done.stdout
    table = (out / 'evaluation.md').read_text()
    assert ('| class | vehicles | rules CCR / precision | bag CCR / precision '
            '| bag+rules CCR / precision | single_frame_rf CCR / precision | paper CCR |') in table
    assert '| 9 | 2 |' in table
    results = json.loads((out / 'evaluation.json').read_text())['methods']
    # Trained on these very passes: the bag has learnt them.
    assert results['bag']['accuracy'] == 1.0
    assert results['single_frame_rf']['classified'] == 6
    for name in ('rules', 'bag', 'bag+rules', 'single_frame_rf'):
        for what in ('ccr', 'precision'):
            assert (out / f'confusion_{name}_{what}.png').read_bytes().startswith(PNG_MAGIC)


def test_train_and_evaluate_on_a_folder_without_passes_say_so(run_cli, tmp_path: Path) -> None:
    for command in (['train', '--dataset', str(tmp_path), '-o', str(tmp_path / 'x')],
                    ['evaluate', '--dataset', str(tmp_path)]):
        done = run_cli(*command)
        assert done.returncode == 1
        assert f'{tmp_path} holds no passes' in done.stderr
        assert 'Traceback' not in done.stderr


def test_a_site_trains_and_evaluates_on_its_own_replayed_and_labelled_vehicles(
        run_cli, demo_run: DemoRun, tmp_path: Path) -> None:
    report = demo_run.report
    assert demo_run.done.returncode == 0
    vehicles = {v['direction']: v for v in json.loads(report.read_text())['vehicles']}
    car, truck = vehicles[1], vehicles[-1]
    labels = tmp_path / 'labels.csv'
    # The car by its track id, the truck by a time window around its pass, as a person
    # watching a video of the site would.
    labels.write_text('track_id,t_start,t_end,fhwa_class,axle_count\n'
                      f'{car["id"]},,,2,2\n'
                      f',{truck["t_pass"] - 0.5},{truck["t_pass"] + 0.5},5,2\n')
    model = tmp_path / 'site.safetensors'
    done = run_cli('train', '--report', str(report), '--labels', str(labels), '-o', str(model),
                   '--epochs', '3', timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    assert '1 report(s): 2 labelled vehicles (0 unlabelled left out)' in done.stdout
    assert BaggingClassifier.load(model).recipe['labels'] == ['labels.csv']
    out = tmp_path / 'evaluation'
    done = run_cli('evaluate', '--report', str(report), '--labels', str(labels), '--model',
                   str(model), '--out', str(out), timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    results = json.loads((out / 'evaluation.json').read_text())['methods']
    assert results['site']['accuracy'] == 1.0  # the two it was trained on
    # Both of the truck's axles are read (the old reader missed one), and the car's two.
    assert 'Axle count right: 1.000 of the trucks (Classes 5-14), 1.000 of all.' in done.stdout
    broken = tmp_path / 'broken.csv'
    broken.write_text('track_id,fhwa_class\n1,2\n2,15\n')
    done = run_cli('train', '--report', str(report), '--labels', str(broken), '-o',
                   str(tmp_path / 'x'))
    assert done.returncode == 1
    assert f'{broken}, line 3: fhwa_class must be 1..14, got 15' in done.stderr


@pytest.mark.parametrize(('args', 'message'), [
    (['--report', 'r.json'], 'give --dataset DIR, or --report R.json --labels L.csv in pairs'),
    (['--dataset', 'd', '--report', 'r.json', '--labels', 'l.csv'],
     'give --dataset, or --report/--labels, not both'),
])
def test_train_names_what_it_needs_to_learn_from(run_cli, tmp_path: Path, args: list[str],
                                                 message: str) -> None:
    done = run_cli('train', *args, '-o', str(tmp_path / 'x'))
    assert done.returncode == 1
    assert message in done.stderr
    assert 'Traceback' not in done.stderr


def test_train_object_type_without_samples_says_so(run_cli, tmp_path: Path) -> None:
    done = run_cli('train-object-type', '-o', str(tmp_path / 'types.safetensors'),
                   '--samples-per-type', '0')
    assert done.returncode == 1
    assert 'two types at least' in done.stdout + done.stderr
    assert 'Traceback' not in done.stderr and not (tmp_path / 'types.safetensors').exists()
