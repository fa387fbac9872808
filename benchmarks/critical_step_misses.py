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
Which via points the critical-step rule misses, and which steps it reports wrongly.

The rule (``extraction.critical_steps``, docs/math.md section 9) reads only the
demonstrations, so this needs no solve: for every suite task and seed it draws the
suite's demonstrations, applies the rule, and prints per via point its relative weight,
its neighbours and how often it was missed, then the false detections and the
precision and recall for each funnel depth ``z``, of the funnels alone
(``extraction.funnel_steps``) and of the product's rule, funnels and the bends of the
mean path at ``--kink-z`` (``extraction.kink_steps``), and both on the exact expert
statistics (what no amount of demonstrations improves).  12 s for the suite's tasks,
25 s for ``--generated 100 130`` (2026-12-22, while a test run shared the machine).

``--generated 100 130`` runs generated tasks the suite does not hold (seeds 100-129)
instead: the check that a rule chosen on the suite holds on tasks it was not chosen on.
``--dt 0.01`` samples every 10 Hz task at 100 Hz (``evaluation.tasks.at_rate``: the same
times, noise and costs per second); the rule reads in ``reading_stride(dt)`` steps, and a
detection finds a via point within ``step_tolerance`` steps (the suite's score), so the
lines also give the precision and recall on the exact steps.  ``--stride 1`` reads in
single steps at any rate (the rule before 2026-12-25, sixth session); ``--noise-window 0
--right-wall 1`` reads intervals against the global noise level with a one-interval right
wall (the sixth session's rule).

    python benchmarks/critical_step_misses.py --demos 20
    python benchmarks/critical_step_misses.py --demos 20 --generated 100 130
    python benchmarks/critical_step_misses.py --demos 20 --generated 100 130 --longest 2
    python benchmarks/critical_step_misses.py --demos 20 --z 2.5 --flat-z 5
    python benchmarks/critical_step_misses.py --demos 20 --z 2.5 --kink-z 4 5 6
    python benchmarks/critical_step_misses.py --demos 20 --run-bend-z -1
    python benchmarks/critical_step_misses.py --demos 20 --wall 1
    python benchmarks/critical_step_misses.py --demos 20 --bend-reach 0 --support-bend-z inf
    python benchmarks/critical_step_misses.py --demos 20 --next-bend-z inf
    python benchmarks/critical_step_misses.py --demos 20 --dt 0.01
    python benchmarks/critical_step_misses.py --demos 20 --dt 0.01 --stride 1
    python benchmarks/critical_step_misses.py --demos 20 --dt 0.01 --noise-window 0 --right-wall 1
"""

import argparse
from collections import Counter

from irl_msd_ros.core.expert import make_expert, sample_demonstrations
from irl_msd_ros.core.extraction import (
    BEND_REACH, bending_funnel_steps, CRITICAL_RUN, CRITICAL_Z, DemonstratedShape,
    funnel_runs, funnel_steps, FUNNEL_WALL, kink_levels, kink_steps, KINK_Z,
    merge_close_steps, NOISE_WINDOW, reading_stride, reported_funnel_steps, RIGHT_WALL,
    RUN_BEND_Z, spread_profile, SUPPORT_Z)
from irl_msd_ros.core.inference import targets_from_states
from irl_msd_ros.core.options import SolverConfig
from irl_msd_ros.evaluation.metrics import matched_steps, step_tolerance
from irl_msd_ros.evaluation.suite import demonstration_seed
from irl_msd_ros.evaluation.tasks import at_rate, generated_task, suite_tasks, SuiteTask
import numpy as np


def weight_of(via) -> float:
    return float(np.trace(np.atleast_2d(via.weight)))


def _rule(z: float, kink_z: float | None, args):
    """Return the critical-step rule of funnels at ``z`` and bends at ``kink_z`` (or none)."""
    def rule(profile, mean, projection, stride) -> set:
        if kink_z is None:
            return set(funnel_steps(profile, z=z, longest=args.longest, flat_z=args.flat_z,
                                    wall=args.wall, stride=stride, **_at_rate(args)))
        # the product's rule (extraction.critical_steps): each flat run's last step unless
        # a bend follows within --bend-reach or at the next step by --next-bend-z (which
        # is then reported instead), its steps where the path bends by --run-bend-z, the
        # bends at kink_z, and the steps of the shallower funnels at SUPPORT_Z that bend
        # by --support-bend-z
        # and with stride > 1 the steps within half an interval merged to one
        runs = funnel_runs(profile, z=z, longest=args.longest, flat_z=args.flat_z,
                           wall=args.wall, stride=stride, **_at_rate(args))
        levels = kink_levels(mean, projection)
        found = set(reported_funnel_steps(runs, levels, z=args.run_bend_z,
                                          reach=args.bend_reach, kink_z=kink_z,
                                          next_z=args.next_bend_z, stride=stride))
        found.update(kink_steps(mean, projection, z=kink_z))
        shallow = funnel_runs(profile, z=SUPPORT_Z, longest=args.longest, wall=args.wall,
                              stride=stride, **_at_rate(args))
        found.update(bending_funnel_steps(shallow, levels, z=args.support_bend_z))
        shape = DemonstratedShape(mean, None, projection, profile, levels, runs, shallow,
                                  stride)
        return set(merge_close_steps(found, shape))
    return rule


def _at_rate(args) -> dict:
    """Return the funnel options read only at a stride above 1 (``funnel_runs``)."""
    return {'noise_window': args.noise_window, 'right_wall': args.right_wall}


def _stride(suite_task: SuiteTask, args) -> int:
    """Return the steps per reading interval the rule reads ``suite_task`` in."""
    return args.stride or reading_stride(suite_task.task.dt)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--demos', type=int, default=20)
    parser.add_argument('--seeds', type=int, default=10)
    parser.add_argument('--z', type=float, nargs='*', default=[2.0, CRITICAL_Z, 3.0, 3.5])
    parser.add_argument('--longest', type=int, default=CRITICAL_RUN,
                        help='longest flat run of adjacent steps (default %(default)s; the '
                        'rule before c645b1d: 2, with z = 3)')
    parser.add_argument('--flat-z', type=float, default=None,
                        help='flatness tolerance of a run, in noise levels (default: z)')
    parser.add_argument('--kink-z', type=float, nargs='*', default=[KINK_Z],
                        help='bend thresholds of the mean path, in noise levels (default '
                        '%(default)s; the product rule joins these bends to the funnels)')
    parser.add_argument('--run-bend-z', type=float, default=RUN_BEND_Z,
                        help="bend, in noise levels, that reports a flat run's steps before "
                        'its last (default %(default)s; inf: the last step alone; -1: the '
                        'whole run, the rule before 2026-12-25)')
    parser.add_argument('--bend-reach', type=int, default=BEND_REACH,
                        help="steps after a flat run's last step within which a bend drops "
                        'it (default %(default)s; 0: never, the rule before 2026-12-25, '
                        'third session)')
    parser.add_argument('--next-bend-z', type=float, default=RUN_BEND_Z,
                        help="bend, in noise levels, of the step right after a flat run's last "
                        'that reports it in place of the last (default %(default)s; inf: '
                        'never, the rule before 2026-12-25, fourth session)')
    parser.add_argument('--support-bend-z', type=float, default=RUN_BEND_Z,
                        help='bend, in noise levels, that reports a step of a shallower '
                        'funnel at SUPPORT_Z (default %(default)s; inf: none, the rule '
                        'before 2026-12-25, third session)')
    parser.add_argument('--wall', type=int, default=FUNNEL_WALL,
                        help='steps before a funnel run whose highest spread is its left wall '
                        '(default %(default)s; 1: the step before, the rule before '
                        '2026-12-25, second session)')
    parser.add_argument('--noise-window', type=int, default=NOISE_WINDOW,
                        help='at a stride above 1: reading intervals either side whose noise '
                        'level a funnel is measured against where larger than the global '
                        'one (default %(default)s; 0: the global level, the sixth '
                        "session's rule of 2026-12-25)")
    parser.add_argument('--right-wall', type=int, default=RIGHT_WALL,
                        help="at a stride above 1: reading intervals after a funnel's run "
                        'whose highest spread is its right wall (default %(default)s; 1: '
                        "the sixth session's rule)")
    parser.add_argument('--generated', type=int, nargs=2, metavar=('FIRST', 'STOP'),
                        help='generated tasks of seeds FIRST..STOP-1 instead of the suite')
    parser.add_argument('--dt', type=float, default=None,
                        help='sample every task sampled slower than this at dt seconds '
                        '(default: as they are)')
    parser.add_argument('--stride', type=int, default=None,
                        help='steps per reading interval (default: reading_stride of each '
                        "task's dt; 1: single steps, the rule before 2026-12-25, sixth "
                        'session)')
    args = parser.parse_args(argv)
    tasks = [generated_task(seed) for seed in range(*args.generated)] if args.generated \
        else suite_tasks()
    if args.dt is not None:
        tasks = [at_rate(t, args.dt) for t in tasks]
    profiles, exact_profiles = [], []
    for suite_task in tasks:
        expert = make_expert(suite_task.task)
        exact_profiles.append((suite_task, spread_profile(expert.marginals.cov,
                                                          suite_task.task.projection),
                               expert.marginals.mean))
        for seed in range(args.seeds):
            states = sample_demonstrations(
                expert, max(args.demos, 50), demonstration_seed(suite_task.seed_name, seed)
            ).states[:args.demos]
            # the targets the suite's solves (and so their critical steps) are built from
            targets = targets_from_states(states, SolverConfig())
            profiles.append((suite_task, spread_profile(targets.cov, suite_task.task.projection),
                             targets.mean))
    for z, kink_z in [(z, None) for z in args.z] + \
            [(CRITICAL_Z, kink_z) for kink_z in args.kink_z]:
        rule = _rule(z, kink_z, args)
        missed, total, wrong = Counter(), Counter(), Counter()
        hits = same_step = detections = 0
        by_task = {}
        for suite_task, profile, mean in profiles:
            vias = {via.step: via for via in suite_task.task.via_points}
            found = rule(profile, mean, suite_task.task.projection, _stride(suite_task, args))
            tolerance = step_tolerance(suite_task.task)
            found_here = matched_steps(found, vias, tolerance)
            hits += found_here
            counts = by_task.setdefault(suite_task.name, [0, 0, 0])
            counts[0] += found_here
            counts[1] += len(found)
            counts[2] += len(vias)
            same_step += len(found & set(vias))
            detections += len(found)
            strongest = max(weight_of(v) for v in vias.values())
            for step, via in vias.items():
                near = sorted(s - step for s in vias if 0 < abs(s - step) <= 2)
                key = (suite_task.name, step, weight_of(via) / strongest, tuple(near))
                total[key] += 1
                missed[key] += not any(abs(s - step) <= tolerance for s in found)
            for step in found:
                offset = min((step - s for s in vias), key=abs)
                if abs(offset) > tolerance:
                    wrong[offset if abs(offset) <= 2 + tolerance else 'other'] += 1
        via_count = sum(total.values())
        builtin = [(missed[k], total[k]) for k in total if k[0] == 'builtin']
        builtin_recall = (f', built-in task recall '
                          f'{1 - sum(m for m, _ in builtin) / sum(n for _, n in builtin):.2f}'
                          if builtin else '')
        exact_hits = exact_found = exact_total = 0
        for suite_task, profile, mean in exact_profiles:
            found = rule(profile, mean, suite_task.task.projection, _stride(suite_task, args))
            truth = {via.step for via in suite_task.task.via_points}
            exact_hits += matched_steps(found, truth, step_tolerance(suite_task.task))
            exact_found += len(found)
            exact_total += len(truth)
        label = 'funnels' if kink_z is None else f'funnels and bends at {kink_z:g}'
        steps = '' if same_step == hits else (
            f" (on the via points' own steps: precision {same_step / max(detections, 1):.3f}, "
            f'recall {same_step / via_count:.3f})')
        print(f'{label}, z = {z:g}, N = {args.demos}: precision {hits / max(detections, 1):.3f}, '
              f'recall {hits / via_count:.3f}{steps}{builtin_recall}; exact statistics: '
              f'precision {exact_hits / max(exact_found, 1):.3f}, recall '
              f'{exact_hits / exact_total:.3f}')
        if z == CRITICAL_Z and kink_z == KINK_Z:
            print('  missed via points (task, step, weight / strongest, other via points '
                  'within 2 steps): missed / seeds')
            for key in sorted(total):
                if missed[key]:
                    name, step, relative, near = key
                    print(f'    {name} step {step}: weight {relative:.3f}, near {list(near)}: '
                          f'{missed[key]} / {total[key]}')
            print('  false detections by offset from the nearest via point:',
                  dict(sorted(wrong.items(), key=str)))
            print('  precision / recall per task: ' + ', '.join(
                f'{name} {hit / max(detected, 1):.2f}/{hit / max(count, 1):.2f}'
                for name, (hit, detected, count) in by_task.items()))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
