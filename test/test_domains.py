"""A replay's ROS domain: one no other replay on the host holds, never the live graph's."""

from __future__ import annotations

import subprocess
import sys
from contextlib import ExitStack
from pathlib import Path

import pytest

from lidar_fhwa.domains import DOMAINS, DomainError, check_domain, own_domain

HOLDER = """
import sys, time
from pathlib import Path
from lidar_fhwa.domains import own_domain
with own_domain(None, Path(sys.argv[1])) as domain:
    print(domain, flush=True)
    time.sleep(60)
"""


def test_replays_side_by_side_get_domains_of_their_own_and_never_the_live_one(
        tmp_path: Path) -> None:
    with ExitStack() as stack:
        claimed = [stack.enter_context(own_domain('7', tmp_path)) for _ in range(20)]

    assert len(set(claimed)) == 20
    assert all(d in DOMAINS and d != 7 for d in claimed)


def test_the_last_free_domain_is_found_and_none_left_is_a_clear_error(tmp_path: Path) -> None:
    with ExitStack() as stack:
        held = {stack.enter_context(own_domain(None, tmp_path)) for _ in range(len(DOMAINS) - 1)}
        (free,) = set(DOMAINS) - held
        with own_domain(None, tmp_path) as last:
            assert last == free
            with pytest.raises(DomainError, match=r'every ROS 2 domain 1-100 is held .*--domain'):
                stack.enter_context(own_domain(None, tmp_path))
        # Released with its context: free again.
        with own_domain(None, tmp_path) as again:
            assert again == free


def test_a_domain_held_by_a_killed_replay_is_free_again(tmp_path: Path) -> None:
    holder = subprocess.Popen([sys.executable, '-c', HOLDER, str(tmp_path)],
                              stdout=subprocess.PIPE, text=True)
    try:
        domain = int(holder.stdout.readline())  # type: ignore[union-attr]
        with ExitStack() as stack:
            taken = {stack.enter_context(own_domain(None, tmp_path))
                     for _ in range(len(DOMAINS) - 1)}
            assert domain not in taken
    finally:
        holder.kill()
        holder.wait()
    with ExitStack() as stack:
        every = {stack.enter_context(own_domain(None, tmp_path)) for _ in DOMAINS}
    assert domain in every


@pytest.mark.parametrize('domain', [-1, 102, 232])
def test_a_domain_out_of_ros_range_is_refused(domain: int) -> None:
    with pytest.raises(DomainError, match=rf'within 0\.\.101 .*got {domain}'):
        check_domain(domain)
