"""The `lidar-fhwa` subcommands that need no graph."""

from __future__ import annotations

from pathlib import Path

REAL = Path(__file__).resolve().parents[2] / 'shared' / 'data' / 'real'


def test_decode_writes_each_scan_of_the_real_bag_as_a_pcd(run_cli, tmp_path: Path) -> None:
    from lidar_fhwa.io import read_pcd

    done = run_cli('decode', str(REAL / 'vlp32c_nebula_bag'), '--out', str(tmp_path))
    assert done.returncode == 0, done.stderr
    files = sorted(tmp_path.glob('*.pcd'))
    assert len(files) == 5
    first = read_pcd(files[0])
    assert first.dtype.names == ('x', 'y', 'z', 'intensity', 'ring', 'time')
    assert len(first) == 26_330


def test_decode_of_a_missing_path_is_one_clear_error(run_cli, tmp_path: Path) -> None:
    done = run_cli('decode', str(tmp_path / 'none.pcap'), '--out', str(tmp_path / 'out'))
    assert done.returncode == 1
    assert done.stderr.strip() == f'lidar-fhwa: no such bag or pcap: {tmp_path}/none.pcap'


def test_unknown_options_are_refused_outside_test(run_cli) -> None:
    done = run_cli('demo', '--bogus')
    assert done.returncode == 2
    assert 'unrecognized arguments: --bogus' in done.stderr
