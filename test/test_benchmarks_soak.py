# Copyright 2026 The irl_msd_ros authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.
"""benchmarks/soak.py: the scheduling sampler keeps only what its windows still read."""

from pathlib import Path
import sys

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'benchmarks'))
import soak  # noqa: E402


def _sampler_with(samples):
    sampler = soak.SchedulingSampler(native_id=0)     # never started: filled by hand
    sampler.samples.extend(samples)
    return sampler


def test_forgetting_keeps_what_a_later_window_reads():
    # (time s, steal ns, run-queue ns): 1 ms of steal and 2 ms of waiting per second
    samples = [(t, 1_000_000 * t, 2_000_000 * t) for t in range(100)]
    sampler = _sampler_with(samples)
    before = sampler.between(40.5, 60.0)
    sampler.forget_before(40.5)
    # the sample before the cutoff stays: between() starts from the last one before start
    assert sampler.samples[0][0] == 40
    assert len(sampler.samples) == 60
    assert sampler.between(40.5, 60.0) == before == pytest.approx((20.0, 40.0))
    assert sampler.between(90.0, 99.0) == pytest.approx((10.0, 20.0))   # from 89 s


def test_forgetting_bounds_the_samples_and_never_empties_them():
    sampler = _sampler_with([(t, t, t) for t in range(10)])
    sampler.forget_before(1e9)
    assert list(sampler.samples) == [(9, 9, 9)]
    sampler.forget_before(1e9)
    assert len(sampler.samples) == 1
