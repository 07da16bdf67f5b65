"""Shared fixtures of the ingest tests."""

from __future__ import annotations

from pathlib import Path

import pytest

REAL_DATA = Path(__file__).resolve().parents[3] / 'shared' / 'data' / 'real'


@pytest.fixture
def real_data() -> Path:
    """Directory of the real sensor recordings (skips when it is absent)."""
    if not REAL_DATA.is_dir():
        pytest.skip(f'real recordings not found at {REAL_DATA}')
    return REAL_DATA


@pytest.fixture
def nebula_bag(real_data: Path) -> Path:
    """The VLP-32C VelodyneScan bag of tier4/nebula."""
    return real_data / 'vlp32c_nebula_bag'


@pytest.fixture
def velodyne_pcap(real_data: Path) -> Path:
    """The 32-beam Velodyne pcap of rust-lidar-utils."""
    return real_data / 'vlp32_outdoor_rust_lidar_utils.pcap'
