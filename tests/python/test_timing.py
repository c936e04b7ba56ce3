"""The timing benchmark's and the tolerance sweeps' own arithmetic (tools/mpic_ref/timing.py,
tolerance.py): cyclictest's output read back, percentiles from its histogram, the plant's
sub-steps and the state timeout per rate, the breaking point of a sweep. The wall-clock runs
themselves are benchmarks (`bench --jitter`), never asserted by a test."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tools"))

from mpic_ref import timing, tolerance  # noqa: E402

# What `cyclictest -q -h N` prints: a histogram of 1-us buckets, then its summary.
CYCLICTEST_OUT = """# /dev/cpu_dma_latency set to 0us
# Histogram
000000 000000
000010 000500
000011 000300
000012 000150
000040 000049
000090 000001
# Total: 000001000
# Min Latencies: 00010
# Avg Latencies: 00012
# Max Latencies: 00090
# Histogram Overflows: 00000
"""


def test_cyclictest_output_is_read_back_as_percentiles():
    stats, counts = timing.parse_cyclictest(CYCLICTEST_OUT)
    assert counts.sum() == 1000 and counts[10] == 500 and counts[90] == 1
    assert stats["p50"] == 10.0    # the 500th of 1000 lies in the 10-us bucket
    assert stats["p99"] == 40.0    # the 990th in the 40-us one
    assert stats["p99.9"] == 40.0  # the 999th too; the 1000th is the 90-us maximum
    assert stats["max"] == 90.0 and stats["count"] == 1000
    with pytest.raises(timing.TimingError, match="no histogram"):
        timing.parse_cyclictest("cyclictest: error\n")


def test_histogram_percentile_and_stats_of_samples():
    counts = np.zeros(10, np.int64)
    counts[[2, 5]] = [3, 1]
    assert timing.histogram_percentile(counts, 50) == 2.0
    assert timing.histogram_percentile(counts, 100) == 5.0
    assert np.isnan(timing.histogram_percentile(np.zeros(3, np.int64), 50))
    s = timing.stats_us(np.array([1000.0, 2000.0, 3000.0, np.nan]))
    assert s["count"] == 3 and s["max"] == 3.0 and s["p50"] == 2.0


def test_substeps_and_timeout_follow_the_rate():
    # The plant's integrator step stays <= 0.1 ms; the state timeout is 10 ms, >= 3 periods.
    assert [timing.substeps_for(r) for r in (250.0, 1000.0, 4000.0, 10000.0)] == [40, 10, 3, 1]
    assert [timing.timeout_periods_for(r) for r in (250.0, 1000.0, 4000.0)] == [3, 10, 40]


def test_breaking_point_is_the_first_failing_value():
    runs = [{"value": v, "passed": p} for v, p in ((3, False), (0, True), (1, True), (2, False))]
    assert tolerance.breaking_point(runs) == 2
    assert tolerance.breaking_point([{"value": 0, "passed": True}]) is None
