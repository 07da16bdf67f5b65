"""The nodes' heap setting: freed temporaries are reused, not page-faulted in anew."""

from __future__ import annotations

import subprocess
import sys

# Temporaries as the inspection makes them: two large ones alive at once, then freed, again
# and again. Each process prints its page faults over the loop.
TEMPORARIES = '''
import resource, sys
import numpy as np
from lidar_fhwa.heap import keep_freed_memory
if sys.argv[1] == 'kept':
    assert keep_freed_memory()
np.ones(10)
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(20):
    a = np.ones(2_500_000)
    b = np.ones(1_000_000)
    c = a + 1.0
    del a, b, c
print(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
'''


def page_faults(heap: str) -> int:
    run = subprocess.run([sys.executable, '-c', TEMPORARIES, heap], capture_output=True,
                         text=True, check=True, timeout=60)
    return int(run.stdout)


def test_kept_heap_faults_in_the_temporaries_once_not_each_time() -> None:
    default, kept = page_faults('default'), page_faults('kept')
    # 20 rounds of 48 MB: by default about 30 k faults here, kept about 1.5 k (the first round).
    assert kept * 5 < default
