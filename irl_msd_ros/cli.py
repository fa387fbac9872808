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
The ``irl-msd`` command line.

- ``irl-msd infer [BAG] --task FILE|default (--known | --simulate N --seed S) [options]``
  learns a reward from a bag of demonstrations or from the demonstrator of a task and
  prints the goals at the critical steps; ``--json OUT`` writes the full result.
- ``irl-msd simulate --task FILE|default --demos N --seed S --out BAG`` records expert
  demonstrations as a rosbag2-compatible bag.
- ``irl-msd bag info BAG`` and ``irl-msd bag recover IN OUT``.
- ``irl-msd evaluate [--quick] [--out DIR]`` runs the evaluation suite;
  ``irl-msd evaluate --combine PART PART ... --out DIR`` writes one report from parts of
  it run separately (``--methods``/``--matchings``).
- ``irl-msd demo [--out BAG]`` runs the five-node graph on the default task.
- ``irl-msd reproduce [--out DIR] [--quick]`` re-runs the thesis' chapter 5.

The solver options are derived from :data:`irl_msd_ros.core.options.PARAMETERS` (the
same ones the inference node declares).  Results go to stdout; progress, warnings and,
with ``--json -``, the human-readable table go to stderr.  User errors exit with status
2 and one line on stderr; a closed pipe (``| head``) ends the output silently.
"""

import argparse
import json
import math
import os
import sys
import time

from irl_msd_ros.core.expert import make_expert, sample_demonstrations
from irl_msd_ros.core.inference import solve, summarize, targets_from_states
from irl_msd_ros.core.options import (
    BY_NAME, MATCHINGS, METHODS, MSD_METHODS, PARAMETERS, SolverConfig)
from irl_msd_ros.core.results import relative_gap
from irl_msd_ros.core.task import resolve_task
import numpy as np


class UserError(Exception):
    """A problem with the command line or its inputs (exit status 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UserError(message)


def _number(kind):
    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f'expected {"an integer" if kind is int else "a number"}, got {text!r}'
            ) from None
        return value
    parse.__name__ = kind.__name__
    return parse


def _boolean(text: str) -> bool:
    lowered = text.lower()
    if lowered in ('true', '1', 'yes'):
        return True
    if lowered in ('false', '0', 'no'):
        return False
    raise argparse.ArgumentTypeError(f'expected true or false, got {text!r}')


def _count(text: str) -> int:
    value = _number(int)(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f'expected a non-negative integer, got {text!r}')
    return value


def _converter(kind: type):
    """Parse a flag's text as an option of type ``kind`` (``1e-3`` is a number)."""
    return _boolean if kind is bool else (str if kind is str else _number(kind))


def add_solver_arguments(parser: argparse.ArgumentParser) -> None:
    """
    One flag per solver option (``--sigma0-sq`` for ``sigma0_sq``), from the option table.

    Values are checked by :class:`SolverConfig` itself, so the CLI accepts exactly what the
    inference node accepts.
    """
    group = parser.add_argument_group('solver options (defaults shared with the node)')
    for parameter in PARAMETERS:
        kind = parameter.kind
        group.add_argument(parameter.flag, dest=parameter.name, type=_converter(kind),
                           default=None, metavar=kind.__name__.upper(),
                           help=parameter.help_text())
    group.add_argument('--ignore-velocities', action='store_const', const='positions',
                       dest='matching_flag',
                       help='the same as --matching positions (thesis eq. 4.8)')
    group.add_argument('--iterations', type=_count, default=None, dest='iterations_flag',
                       metavar='K',
                       help='the same as --max-iterations')


def solver_config(args) -> SolverConfig:
    """Return the :class:`SolverConfig` of the parsed flags (defaults for the absent ones)."""
    values = {p.name: getattr(args, p.name) for p in PARAMETERS
              if getattr(args, p.name) is not None}
    if getattr(args, 'matching_flag', None) and 'matching' not in values:
        values['matching'] = args.matching_flag
    if getattr(args, 'iterations_flag', None) is not None and 'max_iterations' not in values:
        values['max_iterations'] = args.iterations_flag
    try:
        return SolverConfig.from_mapping(values)
    except ValueError as error:
        raise UserError(str(error)) from None


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``irl-msd``."""
    parser = _Parser(prog='irl-msd', description='Online intention inference by IRL-MSD.')
    commands = parser.add_subparsers(dest='command', metavar='COMMAND', parser_class=_Parser)
    commands.required = True
    infer = commands.add_parser('infer', help='learn a reward from demonstrations')
    infer.add_argument('bag', nargs='?', default=None,
                       help='a bag (directory or .mcap) of demonstrations')
    infer.add_argument('--topic', default='/demonstrations',
                       help='topic of the demonstrations in BAG (default /demonstrations)')
    infer.add_argument('--task', default='default',
                       help="task file (YAML/JSON) or 'default' (the thesis task)")
    source = infer.add_mutually_exclusive_group()
    source.add_argument('--known', action='store_true',
                        help="use the expert's exact state statistics")
    source.add_argument('--simulate', type=_count, metavar='N',
                        help='draw N expert demonstrations (with --seed)')
    infer.add_argument('--seed', type=int, default=None,
                       help='seed of the simulated demonstrations (required with --simulate)')
    infer.add_argument('--json', metavar='OUT', default=None,
                       help="write the result as JSON ('-': stdout, and the table to stderr)")
    infer.add_argument('--quiet', action='store_true',
                       help='no progress lines and no table (errors and warnings still)')
    add_solver_arguments(infer)
    simulate = commands.add_parser('simulate', help='record expert demonstrations to a bag')
    simulate.add_argument('--task', default='default',
                          help="task file (YAML/JSON) or 'default'")
    simulate.add_argument('--demos', type=_count, required=True, metavar='N',
                          help='number of demonstrations')
    simulate.add_argument('--seed', type=int, required=True, help='random seed')
    simulate.add_argument('--out', required=True, metavar='BAG',
                          help='bag directory to create')
    simulate.add_argument('--topic', default='/demonstrations',
                          help='topic (default /demonstrations)')
    evaluate = commands.add_parser('evaluate', help='run the evaluation suite')
    evaluate.add_argument('--out', default='docs/evaluation',
                          help='directory for README.md, results.json and the figure '
                          '(default docs/evaluation)')
    evaluate.add_argument('--quick', action='store_true',
                          help='the small subset make test checks (seconds)')
    evaluate.add_argument('--seeds', type=_count, default=None,
                          help='seeded demonstration sets per cell (default 10; 2 quick)')
    evaluate.add_argument('--jobs', type=_count, default=0,
                          help='worker processes (default: one per core)')
    evaluate.add_argument('--methods', nargs='+', choices=METHODS, default=None,
                          metavar='METHOD', help='only these methods (default: all of '
                          f'{", ".join(METHODS)}; a part of the suite, for a change that '
                          'touches only them)')
    evaluate.add_argument('--matchings', nargs='+', choices=MATCHINGS, default=None,
                          metavar='MATCHING', help='only these matchings (default: all of '
                          f'{", ".join(MATCHINGS)})')
    evaluate.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                          dest='overrides', help='a solver option for every solve (an '
                          'experiment against the defaults; repeatable), e.g. '
                          '--set goal_threshold=0.01')
    evaluate.add_argument('--combine', nargs='+', default=None, metavar='PART',
                          help='run nothing: write one report from the results of parts of '
                          'the suite run separately (directories of --methods/--matchings '
                          'runs), each method and matching from exactly one part')
    demo = commands.add_parser('demo', help='run the five-node graph on the default task')
    demo.add_argument('--out', default=None, help='bag directory to record (default: a '
                      'temporary directory)')
    demo.add_argument('--demos', type=_count, default=7, help='demonstrations (default 7)')
    demo.add_argument('--seed', type=int, default=0, help='seed (default 0)')
    demo.add_argument('--period', type=_number(float), default=0.05,
                      help='seconds between demonstrations (default 0.05)')
    reproduce = commands.add_parser(
        'reproduce', help="re-run the thesis' chapter 5 evaluation: tables, figures, README")
    reproduce.add_argument('--out', default='docs/results',
                           help='directory for README.md, results.json and the PNG figures '
                           '(default docs/results)')
    reproduce.add_argument('--quick', action='store_true',
                           help='3 sample sets and a few iterations (a smoke run; the '
                           "numbers are not the report's)")
    bag = commands.add_parser('bag', help='inspect or repair bags')
    bag_commands = bag.add_subparsers(dest='bag_command', metavar='ACTION',
                                      parser_class=_Parser)
    bag_commands.required = True
    info = bag_commands.add_parser('info', help='topics, types, counts and duration')
    info.add_argument('bag')
    info.add_argument('--json', action='store_true', help='print JSON instead of text')
    recover = bag_commands.add_parser('recover',
                                      help='rewrite an unfinished bag as a finished one')
    recover.add_argument('source', metavar='IN')
    recover.add_argument('target', metavar='OUT')
    return parser


class Progress:
    """A periodic progress line on stderr (at most one per second)."""

    def __init__(self, total: int, enabled: bool, label: str):
        self.total, self.enabled, self.label = total, enabled, label
        self.start = self.last = time.monotonic()

    def __call__(self, iteration: int, record: dict) -> None:
        now = time.monotonic()
        if not self.enabled or (now - self.last < 1.0 and iteration < self.total):
            return
        self.last = now
        value = record.get('objective', record.get('dual'))
        extra = ''
        if 'expected_true_reward' in record:
            extra = f', expected true reward {record["expected_true_reward"]:.6g}'
        print(f'{self.label}: iteration {iteration}/{self.total}, objective {value:.6g}'
              f'{extra} ({now - self.start:.1f} s)', file=sys.stderr, flush=True)


def _finite_list(array) -> list:
    """Return a nested list with NaN/Inf as ``None`` (JSON ``null``: an undetermined goal)."""
    array = np.asarray(array, dtype=np.float64)
    return np.where(np.isfinite(array), array, None).tolist()


def run_inference(task, targets, config: SolverConfig, *, source: dict, expert=None,
                  quiet: bool = True) -> dict:
    """
    Run the configured method on ``targets`` and build the JSON result.

    :param task: the :class:`~irl_msd_ros.core.task.Task` (dynamics, projection).
    :param targets: ``q_t``.
    :param config: the solver configuration.
    :param source: where the targets came from (goes into the JSON).
    :param expert: the task's expert when its true reward is known.
    :return: the JSON-ready result.
    """
    true_reward = task.true_reward() if expert is not None else None
    progress = Progress(config.iteration_limit, not quiet, config.method)
    started = time.perf_counter()
    try:
        result = solve(task, targets, config, true_reward=true_reward, callback=progress)
    except ValueError as error:
        raise UserError(str(error)) from None
    elapsed = time.perf_counter() - started
    if result.reward is None:
        raise UserError(f'{config.method} diverged after {result.iterations} iterations')
    goals = summarize(task, targets, result, config)
    history = result.history
    output = {
        'method': config.method, 'iterations': result.iterations,
        'converged': result.converged, 'status': result.status,
        # MSD-REG stopped at its map's rounding level, above tolerance (null: it did not)
        'rounding_level': result.extras.get('rounding_level'),
        'horizon': task.horizon, 'joints': task.joints, 'task_dims': task.task_dims,
        'options': config.to_mapping(),
        # sigma0^2 in effect (sigma0_sq 0: derived from the dynamics noise); null: maxent
        'sigma0_sq_in_effect': (config.reference_variance(task.dynamics())
                                if config.method in MSD_METHODS else None),
        'goals_task': _finite_list(goals.goals_task),
        'weights_task': goals.weights_task.tolist(),
        'weight_trace': goals.weight_trace.tolist(),
        'critical_steps': list(goals.critical_steps),
        # the steps whose covariance was matched (support 'critical'); null: every step
        'covariance_support': (list(result.extras['support'])
                               if 'support' in result.extras else None),
        # NaN where a quantity is undefined (MSD-ACL's residual at iteration 0): null
        'history': {'objective': _finite_list(history.get('objective',
                                                          history.get('dual', []))),
                    'residual': _finite_list(history.get('residual', []))},
        'source': source, 'wall_time_s': elapsed,
    }
    if expert is not None:
        learned = history['expected_true_reward']
        output['expected_reward'] = {'learned_controller': learned[-1],
                                     'expert': expert.expected_reward}
        output['history']['expected_reward'] = _finite_list(learned)
        output['true_via_points'] = [
            {'step': via.step, 'goal': via.goal.tolist(), 'weight': via.weight.tolist()}
            for via in task.via_points]
    return output


def _cells(values, width: int) -> str:
    """Right-aligned numbers; columns widen for large magnitudes but never touch."""
    cells = []
    for value in values:
        if value is None or not math.isfinite(value):
            text = 'n/a'
        elif abs(value) >= 1e6 or (value != 0 and abs(value) < 1e-3):
            text = f'{value:.4e}'
        else:
            text = f'{value:.5f}'
        cells.append(' ' + text.rjust(width - 1))
    return ''.join(cells)


def format_table(result: dict, task) -> str:
    """Return the human-readable summary of a result."""
    true_goals = {via.step: via.goal for via in task.via_points}
    steps = sorted(set(result['critical_steps']) | set(true_goals))
    d = result['task_dims']
    width = 13
    rounding = result.get('rounding_level')
    status = result['status'] if rounding is None else \
        f"{result['status']} at the map's rounding level {rounding:.2g}"
    lines = [f"{result['method']}: {result['iterations']} iterations, status "
             f"{status}, {result['wall_time_s']:.2f} s",
             f"critical steps (learned): {result['critical_steps'] or 'none'}"]
    learned_title = 'learned task-space goal'
    # a task space of one or two dimensions is narrower than its column's title
    goal_width = max(width * d, len(learned_title) + 1)
    header = f"{'step':>5}{learned_title:>{goal_width}}{'weight tr':>13}"
    if true_goals:
        header += f"{'true goal':>{goal_width}}"
    lines.append(header)
    for step in steps:
        goal = result['goals_task'][step - 1]
        row = f'{step:>5}' + _cells(goal, width).rjust(goal_width) + \
            _cells([result['weight_trace'][step - 1]], 13)
        if step in true_goals:
            row += _cells(true_goals[step], width).rjust(goal_width)
        if step not in result['critical_steps']:
            row += '  (not detected as critical)'
        lines.append(row)
    if 'expected_reward' in result:
        learned = result['expected_reward']['learned_controller']
        expert = result['expected_reward']['expert']
        lines.append(f'expected true reward: learned controller {learned:.2f}, expert '
                     f'{expert:.2f} (gap {100 * relative_gap(learned, expert):.3f}%)')
    return '\n'.join(lines)


def command_infer(args) -> int:
    """``irl-msd infer``."""
    config = solver_config(args)
    try:
        task = resolve_task(args.task)
    except ValueError as error:
        raise UserError(str(error)) from None
    expert = make_expert(task) if task.via_points else None
    if args.bag is not None:
        if args.known or args.simulate is not None:
            raise UserError('give either a BAG or --known/--simulate, not both')
        states = read_demonstrations(args.bag, args.topic, task)
        targets = targets_from_states(states, config)
        source = {'kind': 'bag', 'bag': str(args.bag), 'topic': args.topic,
                  'demonstrations': int(states.shape[0])}
    else:
        if not args.known and args.simulate is None:
            raise UserError('give a BAG, --known or --simulate N')
        if expert is None:
            raise UserError(f'task {args.task}: --known and --simulate need via points '
                            '(the true reward of the demonstrator)')
        if args.known:
            targets = expert.marginals
            source = {'kind': 'known'}
        else:
            states = simulated_states(expert, args.simulate, args.seed)
            targets = targets_from_states(states, config)
            source = {'kind': 'simulate', 'demonstrations': args.simulate,
                      'seed': args.seed}
    result = run_inference(task, targets, config, source=source, expert=expert,
                           quiet=args.quiet)
    table_stream = sys.stderr if args.json == '-' else sys.stdout
    if not args.quiet:
        print(format_table(result, task), file=table_stream, flush=True)
    write_json(result, args.json)
    return 0


def simulated_states(expert, count, seed):
    """States of ``count`` seeded demonstrations, shape ``(N, T, n)``."""
    if seed is None:
        raise UserError('--simulate needs --seed')
    if count < 2:
        raise UserError(f'need at least 2 demonstrations, got {count}')
    return sample_demonstrations(expert, count, seed).states


def read_demonstrations(path, topic: str, task) -> np.ndarray:
    """
    Return the demonstrations on ``topic`` of a bag, shape ``(N, T, n)``.

    Malformed messages are reported on stderr and skipped; earlier ones are kept.
    """
    from irl_msd_ros.bag_io import BagError, BagReader, check_topic
    from irl_msd_ros.cdr import demonstration_from_cdr
    from irl_msd_ros.conversions import DEMONSTRATION_TYPE
    states = []
    try:
        reader = BagReader(path)
        for index, message in enumerate(reader.messages([topic])):
            if index == 0:
                check_topic(reader, topic, DEMONSTRATION_TYPE, require_messages=False)
            try:
                demo, _ = demonstration_from_cdr(message.data, joints=task.joints,
                                                 horizon=task.horizon, dt=task.dt)
            except ValueError as error:
                print(f'irl-msd: warning: message {index} on {topic} skipped: {error}',
                      file=sys.stderr)
                continue
            states.append(demo)
        check_topic(reader, topic, DEMONSTRATION_TYPE)
    except BagError as error:
        raise UserError(str(error)) from None
    if not reader.complete:
        print(f'irl-msd: warning: {reader.problem}', file=sys.stderr)
    if len(states) < 2:
        raise UserError(f'bag {path}: {len(states)} valid demonstration(s) on {topic}; '
                        'need at least 2')
    return np.stack(states)


def command_simulate(args) -> int:
    """``irl-msd simulate``."""
    from irl_msd_ros.bag_io import BagError, BagWriter
    from irl_msd_ros.cdr import demonstration_cdr
    from irl_msd_ros.conversions import DEMONSTRATION_TYPE
    try:
        task = resolve_task(args.task)
    except ValueError as error:
        raise UserError(str(error)) from None
    if not task.via_points:
        raise UserError(f'task {args.task}: simulating needs via points (the true reward)')
    if args.demos < 1:
        raise UserError('--demos must be at least 1')
    demos = sample_demonstrations(make_expert(task), args.demos, args.seed)
    try:
        with BagWriter(args.out) as writer:
            writer.add_topic(args.topic, DEMONSTRATION_TYPE)
            for states, actions in zip(demos.states, demos.actions):
                stamp = time.time_ns()
                writer.write(args.topic, demonstration_cdr(states, actions, task.dt, stamp),
                             log_time_ns=stamp)
    except BagError as error:
        raise UserError(str(error)) from None
    print(f'wrote {args.demos} demonstrations of {task.horizon} steps to {args.out} '
          f'({args.topic})')
    return 0


def command_bag(args) -> int:
    """``irl-msd bag info`` and ``irl-msd bag recover``."""
    from irl_msd_ros.bag_io import bag_info, BagError, recover_bag
    try:
        if args.bag_command == 'info':
            info = bag_info(args.bag)
            if args.json:
                print(json.dumps(info, indent=1))
            else:
                print(format_bag_info(info))
            return 0
        summary = recover_bag(args.source, args.target)
    except BagError as error:
        raise UserError(str(error)) from None
    state = 'was complete' if summary['complete'] else f"was damaged: {summary['problem']}"
    print(f"recovered {summary['messages']} messages into {args.target} (the source "
          f'{state})')
    return 0


def format_bag_info(info: dict) -> str:
    """``ros2 bag info``-like text."""
    def stamp(ns):
        if ns is None:
            return 'n/a'
        return f"{time.strftime('%b %d %Y %H:%M:%S', time.gmtime(ns / 1e9))}." \
            f'{ns % 1_000_000_000:09d} ({ns // 1_000_000_000}.{ns % 1_000_000_000:09d})'
    size = sum(f['size'] for f in info['files'])
    lines = [f"Files:             {', '.join(f['path'] for f in info['files'])}",
             f'Bag size:          {size / 1024:.1f} KiB',
             'Storage id:        mcap',
             f"Duration:          {info['duration_ns'] / 1e9:.9f}s",
             f"Start:             {stamp(info['start_ns'])}",
             f"End:               {stamp(info['end_ns'])}",
             f"Messages:          {info['message_count']}",
             'Topic information:']
    for topic in info['topics']:
        lines.append(f"    Topic: {topic['name']} | Type: {topic['type'] or '(no schema)'} | "
                     f"Count: {topic['count']} | Serialization Format: cdr")
    if not info['complete']:
        lines.append(f"Warning: unfinished or damaged: {info['problem']}")
    return '\n'.join(lines)


def parse_overrides(items: list[str]) -> dict:
    """
    ``--set NAME=VALUE`` items as solver options of their declared types.

    :raises UserError: on a malformed item, an unknown name or an invalid value.
    """
    overrides = {}
    for item in items:
        name, separator, text = item.partition('=')
        name = name.strip()
        if not separator:
            raise UserError(f'--set {item}: expected NAME=VALUE')
        if name not in BY_NAME:
            raise UserError(f'--set: unknown option {name!r}')
        try:
            overrides[name] = _converter(BY_NAME[name].kind)(text.strip())
        except argparse.ArgumentTypeError as error:
            raise UserError(f'--set {name}: {error}') from None
    try:
        SolverConfig.from_mapping(overrides)
    except ValueError as error:
        raise UserError(f'--set: {error}') from None
    return overrides


def command_evaluate(args) -> int:
    """``irl-msd evaluate``: the evaluation suite (``make quality``)."""
    from irl_msd_ros.evaluation import report
    log = (lambda message: print(message, file=sys.stderr, flush=True))
    if args.combine is not None:
        given = [flag for flag, value in (('--quick', args.quick), ('--seeds', args.seeds),
                                          ('--jobs', args.jobs), ('--methods', args.methods),
                                          ('--matchings', args.matchings),
                                          ('--set', args.overrides)) if value]
        if given:
            raise UserError(f'--combine runs nothing: {", ".join(given)} would be ignored '
                            '(the parts say how they were run)')
        try:
            summary = report.combine(args.out, args.combine, log=log)
        except ValueError as error:
            raise UserError(str(error)) from None
        print(summary)
        return 0
    overrides = parse_overrides(args.overrides)
    try:
        # evaluate validates its arguments before it runs anything (a failed solve is a
        # record, not an exception)
        summary = report.evaluate(args.out, quick=args.quick, seeds=args.seeds,
                                  jobs=args.jobs or None, overrides=overrides, log=log,
                                  methods=args.methods, matchings=args.matchings)
    except ValueError as error:
        raise UserError(str(error)) from None
    print(summary)
    return 0


def command_reproduce(args) -> int:
    """``irl-msd reproduce``: the thesis' chapter 5 (``make report``)."""
    try:
        import matplotlib  # noqa: F401 - checked before minutes of computing
    except ImportError:
        raise UserError("the report needs matplotlib: pip install 'irl_msd_ros[report]' "
                        '(make report installs it)') from None
    from irl_msd_ros.report import reproduce, ReportConfig
    config = ReportConfig.quick() if args.quick else ReportConfig()
    command = 'irl-msd reproduce' + (' --quick' if args.quick else '') + f' --out {args.out}'
    reproduce(args.out, config, command=command,
              log=lambda message: print(message, file=sys.stderr, flush=True))
    return 0


def write_json(result: dict, path: str | None) -> None:
    """Write ``result`` to ``path`` ('-' = stdout); nothing when ``path`` is None."""
    if path is None:
        return
    text = json.dumps(result, indent=1, allow_nan=False, default=_json_default)
    if path == '-':
        print(text, flush=True)
        return
    try:
        with open(path, 'w', encoding='utf-8') as stream:
            stream.write(text + '\n')
    except OSError as error:
        raise UserError(f'--json {path}: {error.strerror or error}') from None


def _json_default(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    raise TypeError(f'{type(value).__name__} is not JSON serialisable')


COMMANDS = {'infer': command_infer, 'simulate': command_simulate, 'bag': command_bag,
            'evaluate': command_evaluate, 'reproduce': command_reproduce}


def main(argv=None) -> int:
    """Entry point of the ``irl-msd`` console script."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if args.command == 'demo':
            if args.demos < 2:
                raise UserError('--demos must be at least 2')
            from irl_msd_ros.demo_graph import run_demo
            return run_demo(args.out, args.demos, args.seed, args.period)
        return COMMANDS[args.command](args)
    except UserError as error:
        print(f'irl-msd: error: {error}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print('irl-msd: interrupted', file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader went away (``| head``): stop quietly, and keep Python from reporting
        # the failed flush of stdout at exit
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0


if __name__ == '__main__':
    sys.exit(main())
