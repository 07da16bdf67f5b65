"""The `lidar-fhwa` command. Heavy imports (rclpy, Open3D) stay inside the subcommands."""

from __future__ import annotations

import argparse
import json
import os
import random
import shutil
import subprocess
import sys
from collections.abc import Iterator, MutableMapping, Sequence
from contextlib import contextmanager, nullcontext
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
SAMPLE_BAG = ROOT / 'bags' / 'sample_roadside'


class UserError(Exception):
    """A mistake on the command line: one clear line, exit code 1."""


def say(text: str) -> None:
    print(text, flush=True)


def _supervise(script: object, overrides: dict[str, list[str]], in_process: bool) -> int:
    if in_process:
        from lidar_fhwa.graph import run_in_process

        return run_in_process(script, overrides)  # type: ignore[arg-type]
    from lidar_fhwa.supervisor import Supervisor, SupervisorError, format_summary

    try:
        supervisor = Supervisor(script, overrides=overrides)  # type: ignore[arg-type]
    except SupervisorError as error:
        raise UserError(str(error)) from error
    result = supervisor.run()
    say(format_summary(result))
    return 0 if result.ok else 1


def _graph(script_name: str, items: Sequence[str], *, reconstruction_workers: int,
           only: Sequence[str] | None = None) -> tuple[object, dict[str, list[str]]]:
    """The launch script and its parameter overrides, the reconstruction run as that many
    workers, then cut to ``only`` (which may name a worker: one host runs some of them)."""
    from lidar_fhwa.launch_script import (
        LaunchScriptError,
        load_launch_script,
        parse_param_overrides,
        with_workers,
    )

    try:
        script = load_launch_script(script_name, root=ROOT)
        overrides = parse_param_overrides(items)
        if reconstruction_workers != 1:
            script, overrides = with_workers(script, overrides, 'reconstruction',
                                             reconstruction_workers)
        return (script.only(only) if only else script), overrides
    except LaunchScriptError as error:
        raise UserError(str(error)) from error


def cmd_launch(args: argparse.Namespace) -> int:
    script, overrides = _graph(args.script, args.param, only=args.only,
                               reconstruction_workers=args.reconstruction_workers)
    if args.print_config:
        from lidar_fhwa.launch_script import ALL_NODES
        from lidar_fhwa.supervisor import node_command

        for spec in script.nodes:  # type: ignore[attr-defined]
            items = overrides.get(ALL_NODES, []) + overrides.get(spec.name, [])
            say(' '.join(node_command(spec, items, python='python')))
        return 0
    return _supervise(script, overrides, args.in_process)


def recorded_source(source: str, topic: str | None) -> str:
    """The ingest source string of a bag or pcap path (a pcap has no topics)."""
    path = Path(source)
    if not path.exists():
        raise UserError(f'no such bag or pcap: {source}')
    if path.suffix in ('.pcap', '.pcapng'):
        return f'pcap:{path.resolve()}'
    return f'bag:{path.resolve()}' + (f'#{topic}' if topic else '')


def station_sources(source: str) -> list[str]:
    """An inspection bag's ingest settings: each point topic a sensor, and its /tf_static
    (when it has one) in place of the configured extrinsics."""
    from lidar_fhwa.io.bags import POINT_MSGTYPES, open_point_source
    from lidar_fhwa.io.errors import BagError

    path = Path(source).resolve()
    try:
        with open_point_source(path) as bag:
            topics = bag.topics
    except BagError as error:
        raise UserError(str(error)) from error
    points = sorted(t for t, kind in topics.items() if kind in POINT_MSGTYPES)
    if len(points) < 2:
        raise UserError(f'an inspection bag has one point topic per sensor; {source} has '
                        f'{points or "none"}')
    sources = ', '.join(f'"bag:{path}#{t}"' for t in points)
    tf = ['ingest.extrinsics=[0.0]'] if '/tf_static' in topics else []
    return [f'ingest.sources=[{sources}]', *tf]


@contextmanager
def _replay_environment(asked: int | None) -> Iterator[None]:
    """The replay's graph on ROS domain ``asked``, else on one of its own
    (:mod:`lidar_fhwa.domains`), DDS kept on this host and over UDP unless the environment
    says otherwise: the nodes (and, in process, this one) inherit it."""
    from lidar_fhwa.domains import DomainError, check_domain, own_domain

    try:
        with (nullcontext(check_domain(asked)) if asked is not None
              else own_domain(os.environ.get('ROS_DOMAIN_ID'))) as domain:
            os.environ['ROS_DOMAIN_ID'] = str(domain)
            # A station truck's last observation (230 frames, 14 M points), unacknowledged
            # 12 s into the tracker's drain on a loaded host, was lost with Fast DDS's
            # shared memory and arrived over UDP.
            _local_dds(os.environ)
            say(f'replay graph on ROS domain {domain} '
                f'({os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"].lower()} discovery): watch it '
                f'with ROS_DOMAIN_ID={domain}')
            yield
    except DomainError as error:
        raise UserError(str(error)) from error


def replay(source: str, *, report: Path, topic: str | None, rate: float, in_process: bool,
           extra: Sequence[str] = (), station: bool = False,
           reconstruction_workers: int = 1, domain: int | None = None) -> int:
    records = report.with_suffix('.records.jsonl')
    records.unlink(missing_ok=True)
    # The recorder's model files and the carriage pictures of an earlier run would pass for
    # this run's.
    pictures = report.with_suffix('.carriages')
    for folder in (report.with_suffix('.models'), pictures):
        shutil.rmtree(folder, ignore_errors=True)
    if station:
        sources = [*station_sources(source), f'inspection.pictures_dir={pictures.resolve()}']
    else:
        sources = [f'ingest.sources=["{recorded_source(source, topic)}"]']
    script, overrides = _graph('station_replay' if station else 'replay', [
        *sources, f'ingest.rate={rate}',
        f'recorder.report_path={report.resolve()}', f'recorder.records_path={records.resolve()}',
        *extra,
    ], reconstruction_workers=reconstruction_workers)
    with _replay_environment(domain):
        code = _supervise(script, overrides, in_process)
    if not report.exists():
        raise UserError(f'the replay wrote no report (exit code {code}); see the log above')
    from lidar_fhwa.eval.report import format_carriage_table, format_vehicle_table

    report_data = json.loads(report.read_text())
    say(format_vehicle_table(report_data))
    if carriages := format_carriage_table(report_data):
        say(carriages)
    if drawn := sorted(pictures.glob('track_*.png')):
        say(f'carriage pictures: {pictures} ({len(drawn)})')
    say(f'report: {report}')
    return code if report_data['frames'] else 1


def cmd_replay(args: argparse.Namespace) -> int:
    if not args.rate >= 0:
        raise UserError(f'--rate must be >= 0 (0 = as fast as the graph keeps up), got {args.rate}')
    if args.station and args.topic:
        raise UserError('--station reads every point topic of the bag: leave out --topic')
    return replay(args.bag, report=Path(args.report), topic=args.topic, rate=args.rate,
                  in_process=args.in_process, extra=args.param, station=args.station,
                  reconstruction_workers=args.reconstruction_workers, domain=args.domain)


def cmd_demo(args: argparse.Namespace) -> int:
    if not SAMPLE_BAG.exists():
        raise UserError(f'the sample bag {SAMPLE_BAG} is missing from this checkout')
    return replay(str(SAMPLE_BAG), report=Path(args.report), topic=None, rate=0.0,
                  in_process=False)


def cmd_decode(args: argparse.Namespace) -> int:
    from lidar_fhwa.io import IngestError, VelodyneConfig, write_pcd
    from lidar_fhwa.io.sources import iter_finite_source, parse_source

    spec = parse_source(recorded_source(args.source, args.topic))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    written = dropped = 0
    try:
        for item in iter_finite_source(spec, VelodyneConfig(model=args.model)):
            if item.frame is None:
                dropped += 1
                say(f'dropped message at {item.recv_ns}: {item.error}')
                continue
            write_pcd(out / f'{item.frame.stamp_ns}.pcd', item.frame.points)
            written += 1
    except IngestError as error:
        raise UserError(str(error)) from error
    say(f'{written} frames written to {out} ({dropped} dropped)')
    return 0 if written else 1


def cmd_score(args: argparse.Namespace) -> int:
    from lidar_fhwa.eval.errors import EvalError
    from lidar_fhwa.eval.matching import MatchGates
    from lidar_fhwa.eval.score import ScoreConfig, load_report, score_report
    from lidar_fhwa.eval.stages import read_recorded_stages
    from lidar_fhwa.eval.summary import format_summary, write_score
    from lidar_fhwa.eval.truth import TruthCriteria, read_ground_truth

    report_path = Path(args.report)
    out = Path(args.out) if args.out else report_path.with_name(f'{report_path.stem}_score')
    try:
        config = ScoreConfig(
            criteria=TruthCriteria(min_points=args.min_points, min_frames=args.min_frames),
            gates=MatchGates(max_dt_pass_s=args.max_dt_pass, max_lateral_m=args.max_lateral),
            merge_classes_2_3=args.merge_2_3)
        report = load_report(report_path)
        truth = read_ground_truth(args.truth)
        stages = read_recorded_stages(args.tracks) if args.tracks else None
        score = score_report(report, truth, config, stages=stages)
    except EvalError as error:
        raise UserError(str(error)) from error
    score['inputs'] |= {'report': str(report_path), 'truth': str(args.truth)}
    try:
        paths = write_score(score, out)
    except OSError as error:
        raise UserError(f'cannot write the score into {out}: {error}') from error
    say(format_summary(score))
    say(f"score: {paths['score.json']} (and score.md, confusion_*.png beside it)")
    return 0


def _learning_table(args: argparse.Namespace) -> tuple[Any, str, dict]:
    """The table of --dataset, or of the --report/--labels pairs, what it is, and its
    recipe for a classifier's metadata."""
    from lidar_fhwa.eval.labels import labelled_table
    from lidar_fhwa.eval.learning import build_model_table, dataset_recipe

    if args.dataset and args.report:
        raise UserError('give --dataset, or --report/--labels, not both')
    if args.dataset:
        table = build_model_table(args.dataset, workers=args.workers, progress=True)
        return (table, f'Dataset `{args.dataset}`: {len(table.index)} passes',
                {'dataset': dataset_recipe(args.dataset)})
    if not args.report or len(args.report) != len(args.labels or []):
        raise UserError('give --dataset DIR, or --report R.json --labels L.csv in pairs')
    table, unlabelled = labelled_table(list(zip(args.report, args.labels, strict=True)))
    return (table, f'{len(args.report)} report(s): {len(table.index)} labelled vehicles '
            f'({unlabelled} unlabelled left out)',
            {'reports': [Path(r).name for r in args.report],
             'labels': [Path(lab).name for lab in args.labels]})


def cmd_train(args: argparse.Namespace) -> int:
    import time

    from lidar_fhwa.core.bagging import BaggingConfig
    from lidar_fhwa.core.errors import CoreError
    from lidar_fhwa.core.features import EXTENDED_FEATURES, PAPER_FEATURES
    from lidar_fhwa.eval.errors import EvalError
    from lidar_fhwa.eval.learning import train_classifier

    feature_set = {'paper': PAPER_FEATURES, 'extended': EXTENDED_FEATURES}[args.features]
    started = time.monotonic()
    try:
        config = BaggingConfig(epochs=args.epochs)
        table, what, recipe = _learning_table(args)
        source = '--dataset DIR' if args.dataset else '--report R --labels L'
        recipe.update(seed=args.seed, command=f'./lidar-fhwa train {source} --features '
                      f'{args.features} --seed {args.seed} --epochs {args.epochs}')
        classifier = train_classifier(table, feature_set=feature_set, config=config,
                                      seed=args.seed, recipe=recipe, progress=True)
        classifier.save(args.out)
    except (CoreError, EvalError, OSError) as error:
        raise UserError(str(error)) from error
    say(f'{what}; {int(table.built.sum())} of {len(table.index)} became models; '
        f'classes {list(classifier.classes)}; {feature_set}')
    say(f'trained in {time.monotonic() - started:.0f} s -> {args.out} '
        f'({Path(args.out).stat().st_size / 1e6:.1f} MB)')
    return 0


def cmd_train_object_type(args: argparse.Namespace) -> int:
    import time

    from lidar_fhwa.core.errors import CoreError
    from lidar_fhwa.core.object_type import PointNetConfig
    from lidar_fhwa.eval.object_type import (
        TEST_SEED_OFFSET,
        evaluation_markdown,
        object_type_evaluation,
        sample_set,
        train_on_simulated,
        write_object_type_evaluation,
    )

    started = time.monotonic()
    command = (f'./lidar-fhwa train-object-type --samples-per-type {args.samples_per_type} '
               f'--seed {args.seed} --epochs {args.epochs}')
    try:
        classifier = train_on_simulated(args.samples_per_type, seed=args.seed,
                                        config=PointNetConfig(epochs=args.epochs),
                                        command=command, progress=True)
        classifier.save(args.out)
        trained_s = time.monotonic() - started
        clouds, labels = sample_set(args.test_per_type, args.seed + TEST_SEED_OFFSET,
                                    progress=True)
        result = object_type_evaluation(classifier, clouds, labels)
        written = write_object_type_evaluation(
            result, args.evaluation or Path(args.out).with_suffix('.evaluation'))
    except (CoreError, ValueError, OSError) as error:
        raise UserError(str(error)) from error
    say(f'trained on {args.samples_per_type} samples per type in {trained_s:.0f} s -> '
        f'{args.out} ({Path(args.out).stat().st_size / 1e6:.2f} MB)')
    say(f'held out: {args.test_per_type} per type, seed {args.seed + TEST_SEED_OFFSET}')
    say(evaluation_markdown(result).rstrip())
    say(f'wrote {", ".join(str(p) for p in written)}')
    return 0


def cmd_calibrate_station(args: argparse.Namespace) -> int:
    import math

    import numpy as np
    import yaml

    from lidar_fhwa.core.errors import CoreError
    from lidar_fhwa.core.road_frame import Extrinsics
    from lidar_fhwa.core.station_calibration import BoxTarget, calibrate_sensor
    from lidar_fhwa.io.bags import open_point_source
    from lidar_fhwa.io.errors import IngestError

    try:
        params = yaml.safe_load(Path(args.params).read_text())['/**']['ros__parameters']
        topics = [s.removeprefix('topic:') for s in params['sources']]
        start = [float(v) for v in params['extrinsics']]
    except (OSError, yaml.YAMLError, KeyError, TypeError, ValueError) as error:
        raise UserError(f'{args.params}: no station sources and extrinsics: {error}') from error
    if len(start) != 6 * len(topics):
        raise UserError(f'{args.params}: {len(topics)} sensors need 6 extrinsics each')
    length, width, height = args.box
    x, y, yaw = args.at
    results = []
    try:
        target = BoxTarget(length, width, height, x, y, yaw)
        for k, topic in enumerate(topics):
            with open_point_source(Path(args.bag), topic=topic) as bag:
                sweeps = [f.frame.points for f in bag.frames() if f.frame is not None]
            if not sweeps:
                raise UserError(f'{args.bag}: no readable sweep on {topic}')
            points = np.concatenate(sweeps[:args.sweeps])
            xyz = np.stack([points['x'], points['y'], points['z']], axis=1).astype(np.float64)
            initial = Extrinsics.from_list(start[6 * k:6 * k + 6])
            results.append(calibrate_sensor(xyz, target, initial))
            fit = results[-1]
            say(f'{topic}: {min(len(sweeps), args.sweeps)} sweeps; x y z '
                f'{fit.extrinsics.x_m:.3f} {fit.extrinsics.y_m:.3f} {fit.extrinsics.z_m:.3f} m, '
                f'roll pitch yaw {math.degrees(fit.extrinsics.roll_rad):.2f} '
                f'{math.degrees(fit.extrinsics.pitch_rad):.2f} '
                f'{math.degrees(fit.extrinsics.yaw_rad):.2f} deg; residual: box '
                f'{1e3 * fit.box_rms_m:.1f} mm RMS over {fit.box_points} points, ground '
                f'{1e3 * fit.ground_rms_m:.1f} mm over {fit.ground_points}')
    except (CoreError, IngestError) as error:
        raise UserError(str(error)) from error
    values = ', '.join(f'{v:.6f}' for fit in results for v in fit.values)
    say(f'extrinsics: [{values}]')
    return 0


def cmd_evaluate(args: argparse.Namespace) -> int:
    from lidar_fhwa.core.bagging import BaggingClassifier
    from lidar_fhwa.core.class_rules import load_rule_table
    from lidar_fhwa.core.classification import ClassificationConfig
    from lidar_fhwa.core.errors import CoreError
    from lidar_fhwa.eval.baseline import single_frame_table, train_single_frame_rf
    from lidar_fhwa.eval.errors import EvalError
    from lidar_fhwa.eval.learning import (
        axle_count_accuracy,
        dnn_classes,
        evaluation,
        fused_classes,
        mean_ccr_all,
        rule_classes,
        write_evaluation,
    )

    if args.baseline_train and not args.dataset:
        raise UserError('--baseline-train needs --dataset: a report keeps no single frames')
    try:
        table, what, _ = _learning_table(args)
        rules = load_rule_table(args.rules or ROOT / 'config' / 'class_rules.yaml')
        predictions = {'rules': rule_classes(table, rules)}
        for path in args.model:
            classifier = BaggingClassifier.load(path)
            predictions[Path(path).stem] = dnn_classes(table, classifier)
            # What the classification node gives: the DNN fused with the rules.
            predictions[f'{Path(path).stem}+rules'] = fused_classes(
                table, rules, classifier, ClassificationConfig())
        if args.baseline_train:
            train_x, train_y = single_frame_table(args.baseline_train)
            forest = train_single_frame_rf(train_x, train_y, seed=0)
            test_x, _ = single_frame_table(args.dataset)
            predictions['single_frame_rf'] = [int(c) for c in forest.predict(test_x)]
        results = evaluation(table, predictions, merge=args.merge_2_3)
        trucks, everyone = (axle_count_accuracy(table, trucks_only=t) for t in (True, False))
        notes = [f'{what}, {int(table.built.sum())} became models.',
                 'Axle count right: ' + ('no true axle counts given.' if everyone is None else
                                         f'{"-" if trucks is None else f"{trucks:.3f}"} of the '
                                         f'trucks (Classes 5-14), {everyone:.3f} of all.')]
        out = Path(args.out or Path(args.dataset or Path(args.report[0]).parent) / 'evaluation')
        written = write_evaluation(results, out, notes=notes)
    except (CoreError, EvalError, OSError) as error:
        raise UserError(str(error)) from error
    for line in notes:
        say(line)
    for name, summary in results.items():
        say(f'{name}: mean CCR {mean_ccr_all(summary):.3f} (unclassified counted wrong), '
            f'{summary["missing"]} without a class')
    say(f'wrote {", ".join(str(p) for p in written)}')
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    from lidar_fhwa.eval.errors import EvalError
    from lidar_fhwa.eval.score import load_report
    from lidar_fhwa.io.errors import TmgError
    from lidar_fhwa.io.tmg import export_report, format_summary, load_station, write_export

    try:
        report = load_report(args.report)
        station = load_station(args.station)
        export = export_report(report, station, interval_min=args.interval, fmt=args.format)
    except (EvalError, TmgError) as error:
        raise UserError(str(error)) from error
    try:
        paths = write_export(export, args.out)
    except OSError as error:
        raise UserError(f'cannot write the TMG records into {args.out}: {error}') from error
    say(format_summary(export))
    for path in paths:
        say(f'wrote {path}')
    return 0


def cmd_simulate(args: argparse.Namespace) -> int:
    from lidar_fhwa.io import IngestError
    from lidar_fhwa.sim.errors import SimError
    from lidar_fhwa.sim.scenario import load_scenario
    from lidar_fhwa.sim.simulate import write_simulation_bag

    try:
        scenario = load_scenario(args.scenario)
        count = write_simulation_bag(scenario, args.out, seed=args.seed, duration_s=args.duration,
                                     workers=args.workers, progress=True)
    except (SimError, IngestError) as error:
        raise UserError(str(error)) from error
    sensors = ', '.join(f'{s.model} on {s.topic}' for s in scenario.sensors)
    say(f'{args.out}: {count} frames of {scenario.name} (seed {args.seed}): {sensors}, '
        f'ground truth on /lidar_fhwa/ground_truth')
    return 0


def cmd_simulate_dataset(args: argparse.Namespace) -> int:
    from lidar_fhwa.sim.dataset import DatasetConfig, make_dataset
    from lidar_fhwa.sim.errors import SimError

    try:
        config = DatasetConfig(passes=args.passes, class_mix=args.mix, model=args.model)
        written, errors = make_dataset(args.out, config, seed=args.seed, workers=args.workers,
                                       progress=True)
    except SimError as error:
        raise UserError(str(error)) from error
    for error in errors:
        say(f'failed: {error}')
    say(f'{args.out}: {written} passes written ({config.passes} in the recipe, '
        f'{len(errors)} failed)')
    return 1 if errors else 0


def _filled(default: Any, values: dict[str, Any]) -> Any:  # noqa: ANN401 - a config
    """``default`` (a config dataclass) with the fields ``values`` names, nested ones by dict."""
    import dataclasses

    changes = {}
    for item in dataclasses.fields(default):
        if item.name not in values:
            continue
        current, value = getattr(default, item.name), values[item.name]
        if dataclasses.is_dataclass(current):
            changes[item.name] = _filled(current, value)
        else:
            changes[item.name] = tuple(value) if isinstance(current, tuple) else value
    return dataclasses.replace(default, **changes)


def reconstruction_config(params: Path) -> object:
    """The ReconstructionConfig the node given ``params`` (a ROS parameter file) runs with."""
    import yaml

    from lidar_fhwa.core.errors import ConfigError
    from lidar_fhwa.core.reconstruction import ReconstructionConfig

    try:
        values = yaml.safe_load(params.read_text())['/**']['ros__parameters']
        # The node's other parameters (frame_id, drain_s) are no config field: not taken.
        return _filled(ReconstructionConfig(), values)
    except (OSError, yaml.YAMLError, KeyError, TypeError, AttributeError) as error:
        raise UserError(f'cannot read /**: ros__parameters of {params}: {error}') from error
    except ConfigError as error:
        raise UserError(f'{params}: {error}') from error


def cmd_view(args: argparse.Namespace) -> int:
    from lidar_fhwa.core.errors import CoreError
    from lidar_fhwa.eval.model_plot import load_model_view, plot_model
    from lidar_fhwa.io import IngestError
    from lidar_fhwa.sim.errors import SimError

    source = Path(args.model)
    if not source.exists():
        raise UserError(f'no such model or pass file: {source}')
    out = Path(args.out) if args.out else source.with_suffix('.png')
    try:
        view = load_model_view(source, reconstruction_config(Path(args.params)))
    except (IngestError, SimError, CoreError) as error:
        raise UserError(str(error)) from error
    if not len(view.points):
        raise UserError(f'{source}: the model has no points')
    try:
        plot_model(view, out)
    except OSError as error:
        raise UserError(f'cannot write {out}: {error}') from error
    say(view.title)
    say(f'picture: {out}')
    return 0


def _local_dds(env: MutableMapping[str, str]) -> None:
    """DDS kept on this host and over UDP, unless ``env`` says otherwise.

    Measured here: with Fast DDS's shared-memory transport, the demo graph run right after
    the replay-graph tests lost its final VehicleObservations (0 of 2 reported); over UDPv4
    alone it got both. Open: the shared-memory loss itself (see the issue 4 note).
    """
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env.setdefault('FASTDDS_BUILTIN_TRANSPORTS', 'UDPv4')


def test_environment() -> dict[str, str]:
    """DDS kept on this host, and a domain of its own so parallel runs cannot hear each other."""
    env = dict(os.environ)
    # Random, not from the pid: CI jobs side by side on one host have the same small pids.
    env.setdefault('ROS_DOMAIN_ID', str(1 + random.SystemRandom().randrange(100)))
    _local_dds(env)
    return env


def cmd_test(args: argparse.Namespace) -> int:
    named = [a for a in args.pytest_args if not a.startswith('-')]
    # A worker a core (pytest-xdist), the graph's tests on one of them (test/conftest.py's
    # groups): on this machine's two cores the suite ran in 741 s, not 1040 s. A later -n
    # overrides.
    command = [sys.executable, '-m', 'pytest', '-p', 'no:cacheprovider', '-n', 'auto',
               '--dist', 'loadgroup', *([] if named else [str(ROOT / 'test')]),
               *args.pytest_args]
    return subprocess.call(command, cwd=ROOT, env=test_environment())


def cmd_env(args: argparse.Namespace) -> int:
    command = list(args.command)
    if command and command[0] == '--':
        command = command[1:]
    if not command:
        raise UserError('usage: lidar-fhwa env -- CMD [ARGS...]')
    if shutil.which(command[0]) is None:
        raise UserError(f'command not found: {command[0]}')
    os.execvp(command[0], command)


def _learning_sources(p: argparse.ArgumentParser) -> None:
    p.add_argument('--dataset', metavar='DIR',
                   help='a simulate-dataset folder; its models are built once into DIR/models.npz')
    p.add_argument('--report', action='append', metavar='JSON',
                   help='a replay report, its models beside it (repeat, paired with --labels)')
    p.add_argument('--labels', action='append', metavar='CSV',
                   help='labels of that report: track_id or t_start,t_end; fhwa_class'
                        '[,axle_count]')


def parser() -> argparse.ArgumentParser:
    top = argparse.ArgumentParser(prog='lidar-fhwa', description=__doc__)
    sub = top.add_subparsers(dest='command', required=True)

    def graph_options(p: argparse.ArgumentParser) -> None:
        p.add_argument('-p', '--param', action='append', default=[], metavar='NODE.NAME=VALUE',
                       help='set a node parameter (value read as YAML)')
        p.add_argument('--in-process', action='store_true',
                       help='run every node in this process on one executor')
        p.add_argument('--reconstruction-workers', type=int, default=1, metavar='N',
                       help='reconstruction nodes side by side (reconstruction_0 ...), each '
                            'building every Nth track: one per spare core')

    p = sub.add_parser('demo', help='replay the shipped sample bag')
    p.add_argument('--report', default='out/demo_report.json')
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser('test', help='run the test suite (extra arguments go to pytest)')
    p.add_argument('pytest_args', nargs=argparse.REMAINDER)
    p.set_defaults(func=cmd_test)

    p = sub.add_parser('replay', help='run the replay graph over a bag or pcap')
    p.add_argument('bag')
    p.add_argument('--report', default='out/report.json')
    p.add_argument('--topic', help='point topic (default: auto-detected)')
    p.add_argument('--rate', type=float, default=0.0,
                   help='1.0 = recorded rate; 0 = as fast as the graph keeps up (default)')
    p.add_argument('--station', action='store_true',
                   help='an inspection-station bag: the two-Livox graph with carriage '
                        'inspection (launch_scripts/station_replay.yaml)')
    p.add_argument('--domain', type=int, metavar='N',
                   help='ROS domain of its graph (default: one that no other replay on this '
                        'host holds and that is not $ROS_DOMAIN_ID, where a live graph runs)')
    graph_options(p)
    p.set_defaults(func=cmd_replay)

    p = sub.add_parser('decode', help='decode a bag or pcap into binary PCD files')
    p.add_argument('source')
    p.add_argument('--out', required=True)
    p.add_argument('--topic')
    p.add_argument('--model', help='Velodyne model (default: from the packets)')
    p.set_defaults(func=cmd_decode)

    p = sub.add_parser('simulate', help='simulate a named scenario into a bag with ground truth')
    p.add_argument('--scenario', required=True,
                   help='a name in bags/scenarios/ (e.g. single_lane_truck_scale) or a YAML path')
    p.add_argument('--out', required=True, metavar='BAG', help='bag directory to create')
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--duration', type=float, metavar='S', help="default: the scenario's")
    p.add_argument('--workers', type=int, default=max(1, (os.cpu_count() or 1)),
                   help='processes simulating frames (default: one per core)')
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser('simulate-dataset',
                       help='simulate single-vehicle passes into per-vehicle observations')
    p.add_argument('--out', required=True, metavar='DIR',
                   help='dataset directory (created, or resumed if it has the same recipe)')
    p.add_argument('--passes', type=int, default=140)
    p.add_argument('--mix', choices=('balanced', 'truck_scale'), default='balanced',
                   help='classes in turn, or the truck-scale site mix')
    p.add_argument('--model', default='VLP-32C', help='sensor model (VLP-32C, VLP-16)')
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--workers', type=int, default=max(1, (os.cpu_count() or 1)))
    p.set_defaults(func=cmd_simulate_dataset)

    p = sub.add_parser('score', help='score a replay report against simulator ground truth')
    p.add_argument('report', help='report JSON written by replay')
    p.add_argument('--truth', required=True, metavar='BAG', help='simulator bag with ground truth')
    p.add_argument('--tracks', metavar='BAG',
                   help='recorded bag of tracks/objects/models to score the stages too')
    p.add_argument('--out', metavar='DIR', help='output folder (default: <report stem>_score/)')
    g = p.add_argument_group('truth and matching')
    g.add_argument('--min-points', type=int, default=30,
                   help='points a frame needs of a vehicle to count (default 30)')
    g.add_argument('--min-frames', type=int, default=3,
                   help='such frames an expected vehicle needs (default 3)')
    g.add_argument('--max-dt-pass', type=float, default=0.5, metavar='S',
                   help='largest pass-time difference of a match (default 0.5 s)')
    g.add_argument('--max-lateral', type=float, default=2.0, metavar='M',
                   help='largest lateral difference of a match (default 2 m)')
    g.add_argument('--merge-2-3', action='store_true',
                   help='score Classes 2 and 3 as one, as the source paper did')
    p.set_defaults(func=cmd_score)

    p = sub.add_parser('train', help='train the bagging DNN on a simulate-dataset folder, or on '
                                     'replayed bags labelled in a CSV')
    _learning_sources(p)
    p.add_argument('-o', '--out', required=True, metavar='FILE', help='classifier (.safetensors)')
    p.add_argument('--features', choices=('paper', 'extended'), default='extended',
                   help="the paper's 200 lower-profile values, or those with size and axles")
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--epochs', type=int, default=60, help='epochs per member')
    p.add_argument('--workers', type=int, default=1, help='processes building the models')
    p.set_defaults(func=cmd_train)

    p = sub.add_parser('evaluate', help='classifiers and the rules on a simulate-dataset folder:'
                                        ' confusion matrices and per-class tables')
    _learning_sources(p)
    p.add_argument('--model', nargs='*', default=[], metavar='FILE',
                   help='classifiers written by train (the rules are always evaluated)')
    p.add_argument('--rules', metavar='YAML', help='class rule table (default: config/)')
    p.add_argument('--out', metavar='DIR', help='output folder (default: DIR/evaluation)')
    p.add_argument('--baseline-train', metavar='DIR',
                   help="also the paper's single-frame random forest, trained on this dataset")
    p.add_argument('--merge-2-3', action='store_true', help='score Classes 2 and 3 as one')
    p.add_argument('--workers', type=int, default=1, help='processes building the models')
    p.set_defaults(func=cmd_evaluate)

    p = sub.add_parser('train-object-type',
                       help='train the object-type PointNet (car / cyclist / pedestrian / '
                            'other) on simulated samples and score it on held-out ones')
    p.add_argument('-o', '--out', required=True, metavar='FILE', help='model (.safetensors)')
    p.add_argument('--samples-per-type', type=int, default=1500, metavar='N')
    p.add_argument('--test-per-type', type=int, default=250, metavar='N')
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--epochs', type=int, default=30)
    p.add_argument('--evaluation', metavar='DIR',
                   help='where the held-out scores go (default: FILE with .evaluation)')
    p.set_defaults(func=cmd_train_object_type)

    p = sub.add_parser('calibrate-station',
                       help="fit the inspection station's sensor extrinsics to a recorded "
                            'calibration box on the lane; prints them and the residual')
    p.add_argument('bag', help='a recording of the still box, one point topic per sensor')
    p.add_argument('--box', nargs=3, type=float, required=True, metavar=('L', 'W', 'H'),
                   help='its size [m]; tall enough (about 2.5 m) for the upper sensor to '
                        'see its near face')
    p.add_argument('--at', nargs=3, type=float, default=(0.0, 0.0, 0.0),
                   metavar=('X', 'Y', 'YAW'), help='its footprint centre [m] and yaw [deg], '
                                                   'station frame (default: 0 0 0)')
    p.add_argument('--sweeps', type=int, default=10, help='sweeps per sensor (default 10)')
    p.add_argument('--params', default=str(ROOT / 'config' / 'station_ingest.yaml'),
                   help='the sources and start extrinsics (default: config/station_ingest.yaml)')
    p.set_defaults(func=cmd_calibrate_station)

    p = sub.add_parser('export', help="a report's vehicles as FHWA TMG records: per-vehicle W "
                                      'and per-interval class counts C')
    p.add_argument('report', help='report JSON written by replay')
    p.add_argument('--station', required=True, metavar='YAML',
                   help='TMG station metadata (example: config/tmg_station.yaml)')
    p.add_argument('-o', '--out', required=True, metavar='DIR', help='folder for the records')
    p.add_argument('--interval', type=int, choices=(15, 60), default=60,
                   help='class-count interval in minutes (default 60)')
    p.add_argument('--format', choices=('fixed', 'pipe'), default='fixed',
                   help="the TMG's fixed-width columns (default) or its pipe-delimited form")
    p.set_defaults(func=cmd_export)

    p = sub.add_parser('view', help='draw a vehicle model (side, top, densest frame) as a PNG')
    p.add_argument('model', help="a recorder's model PCD (<report stem>.models/track_<id>.pcd) "
                                 'or a pass of simulate-dataset (passes/NNNNNN.npz), '
                                 'reconstructed here')
    p.add_argument('-o', '--out', metavar='PNG', help='default: the input path with .png')
    p.add_argument('--params', default=str(ROOT / 'config' / 'reconstruction.yaml'),
                   help="reconstruction parameters for a pass (default: the node's)")
    p.set_defaults(func=cmd_view)

    p = sub.add_parser('launch', help='run a launch script (a name in launch_scripts/ or a path)')
    p.add_argument('script')
    p.add_argument('--only', nargs='+', metavar='NODE', help='run only these nodes')
    p.add_argument('--print-config', action='store_true',
                   help='print each node command line with its parameters, then exit')
    graph_options(p)
    p.set_defaults(func=cmd_launch)

    p = sub.add_parser('env', help='run a command inside the sourced ROS 2 environment')
    p.add_argument('command', nargs=argparse.REMAINDER)
    p.set_defaults(func=cmd_env)
    return top


def main(argv: Sequence[str] | None = None) -> int:
    args, unknown = parser().parse_known_args(argv)
    if args.command == 'test':
        args.pytest_args = unknown + args.pytest_args  # pytest's own options pass through
    elif unknown:
        parser().error(f'unrecognized arguments: {" ".join(unknown)}')
    try:
        return int(args.func(args))
    except UserError as error:
        print(f'lidar-fhwa: {error}', file=sys.stderr)
        return 1


if __name__ == '__main__':
    raise SystemExit(main())
