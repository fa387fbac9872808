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
"""
How far from the demonstrated mean the goals of stored suite solves lie, in extents.

The measurement behind ``extraction.GOAL_REACH`` (docs/math.md section 8): each chosen
solve of ``results.json`` is run again as the suite ran it, with the goal reach switched
off, and per solve it prints the largest offset of a determined goal direction from the
demonstrated mean, ``|V' (g - mu)|`` over the eigen-directions ``V`` of ``W_t``, divided by
``extraction.demonstrated_extent``: at the via-point steps and at the others, beside the
stored goal error and largest goal.  Chosen: the solves whose largest goal exceeded
``--above`` times the largest true goal, and every ``--every``-th other one (every
``3 --every``-th of MaxCausalEnt-IRL, whose solves are the slowest).  An earlier form
(offsets against the mean path's diagonal alone) re-ran the 372 solves of 7a5cfd9's run
above 10x in about 12 min on 2 cores, and the first 55 of ``--every 13`` in about 9.

    python benchmarks/goal_offsets.py docs/evaluation/results.json --above 10 --every 13
"""

import argparse
from concurrent.futures import ProcessPoolExecutor
import dataclasses
import json
from pathlib import Path
import sys

from irl_msd_ros.core.expert import make_expert, sample_demonstrations
from irl_msd_ros.core.extraction import demonstrated_extent
from irl_msd_ros.core.inference import solve, summarize, targets_from_states
from irl_msd_ros.core.options import BY_NAME
from irl_msd_ros.evaluation.suite import demonstration_seed, record_key, SuiteSpec
import numpy as np


def offsets(key: tuple) -> tuple[float, float]:
    """Largest goal offset in extents at the via points and elsewhere, for one solve."""
    name, count, seed, method, matching = key
    spec = SuiteSpec()
    task = next(t for t in spec.tasks if t.name == name).task
    config = dataclasses.replace(spec.config(method, matching),
                                 goal_reach=BY_NAME['goal_reach'].high)
    expert = make_expert(task)
    targets = expert.marginals if count == 0 else targets_from_states(
        sample_demonstrations(expert, count, demonstration_seed(name, seed)).states, config)
    result = solve(task, targets, config)
    if result.reward is None:
        return np.nan, np.nan
    goals = summarize(task, targets, result, config)
    mean = targets.mean[:, :task.joints]
    _, vectors = np.linalg.eigh(goals.weights_joint)
    along = np.abs(np.einsum('tji,tj->ti', vectors, np.nan_to_num(goals.goals_joint - mean)))
    relative = along.max(axis=1) / demonstrated_extent(mean, targets.cov)
    vias = [via.step - 1 for via in task.via_points]
    others = np.delete(relative, vias)
    return float(relative[vias].max()), float(others.max()) if others.size else 0.0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('results', type=Path)
    parser.add_argument('--above', type=float, default=10.0)
    parser.add_argument('--every', type=int, default=0, help='0: no others')
    parser.add_argument('--jobs', type=int, default=0, help='workers (default: per core)')
    args = parser.parse_args(argv)
    records = json.loads(args.results.read_text())['records']
    chosen = [r for i, r in enumerate(records)
              if (r.get('goal_ratio') or 0.0) > args.above or
              (args.every and i % (args.every * (3 if r['method'] == 'maxcausalent' else 1))
               == 0)]
    with ProcessPoolExecutor(max_workers=args.jobs or None) as pool:
        found = list(pool.map(offsets, [record_key(r) for r in chosen]))
    print(f'{len(chosen)} solves; goal offsets from the demonstrated mean in extents:')
    for record, (via, other) in zip(chosen, found):
        print(f"  {record['task']} N={record['count']} seed {record['seed']} "
              f"{record['method']} {record['matching']}: via points {via:.3g}, other "
              f"steps {other:.3g} (goal error {record.get('goal_error')}, largest goal "
              f"{record.get('goal_ratio')})")
    return 0


if __name__ == '__main__':
    sys.exit(main())
