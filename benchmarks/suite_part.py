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
Take some methods and matchings of an earlier suite run as a part (``evaluate --combine``).

Writes the part's ``results.json``, ``README.md`` and figure into ``--out``, with the
records unchanged (not re-scored) and labelled with the command and commit that computed
them: the run's own where its file records them, else ``--command`` and ``--commit``
(files written before ``irl-msd evaluate`` recorded them need both); of a combination
(``evaluate --combine``), the part's that computed them.  A part with every
method and matching of the run keeps the run's wall time; a smaller one gets the sum of
its solves' times (what one worker would take).  Seconds.

    git show 8e55ef9:docs/evaluation/results.json > /tmp/c1f99b9.json
    python benchmarks/suite_part.py /tmp/c1f99b9.json --methods msd-acl --commit c1f99b9
        --command 'irl-msd evaluate --out docs/evaluation' --out PART      (one line)
"""

import argparse
from dataclasses import replace
from pathlib import Path
import shlex
import sys

from irl_msd_ros.core.options import MATCHINGS, METHODS
from irl_msd_ros.evaluation import report


def take_part(data: dict, methods=None, matchings=None) -> tuple:
    """
    Return ``(spec, records, seconds)`` of the chosen methods and matchings of a run.

    :raises ValueError: on a method or matching the run does not hold.
    """
    spec = report.spec_of(data['spec'])
    chosen = {}
    for name, wanted in (('methods', methods), ('matchings', matchings)):
        held = data['spec'][name]
        if wanted:
            missing = sorted(set(wanted) - set(held))
            if missing:
                raise ValueError(f'{name}: {", ".join(missing)} not in the run '
                                 f'({", ".join(held)})')
        chosen[name] = tuple(m for m in held if not wanted or m in wanted)
    records = [r for r in data['records']
               if r['method'] in chosen['methods'] and r['matching'] in chosen['matchings']]
    whole = all(tuple(data['spec'][name]) == chosen[name] for name in chosen)
    seconds = float(data.get('wall_time_s', 0.0)) if whole else \
        sum(float(r.get('wall_time', 0.0)) for r in records)
    return replace(spec, **chosen), records, seconds


def origin_of(data: dict, methods, matchings) -> tuple:
    """
    Return ``(command, commit)`` that computed the chosen records, or ``(None, None)``.

    A combination (``evaluate --combine``) was computed by its parts, not by its own
    command: the chosen methods and matchings must then lie in one part, whose command and
    commit are theirs.

    :raises ValueError: when they come from more than one part of a combination.
    """
    parts = data.get('parts')
    if not parts:
        return data.get('command'), data.get('commit')
    holding = [part for part in parts
               if any(m in part['methods'] and g in part['matchings']
                      for m in methods for g in matchings)]
    if len(holding) != 1:
        raise ValueError(f'the chosen records come from {len(holding)} parts of the '
                         'combination: take one part at a time')
    return holding[0].get('command'), holding[0].get('commit')


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('results', help="an earlier run's results.json (or its directory)")
    parser.add_argument('--out', required=True, help='directory of the part')
    parser.add_argument('--methods', nargs='+', choices=METHODS, default=None)
    parser.add_argument('--matchings', nargs='+', choices=MATCHINGS, default=None)
    parser.add_argument('--commit', default=None,
                        help='the commit that computed the records (if the file lacks it)')
    parser.add_argument('--command', default=None,
                        help='the command that computed them (if the file lacks it)')
    args = parser.parse_args(argv)
    try:
        data = report.load_results(args.results)
        spec, records, seconds = take_part(data, args.methods, args.matchings)
        command, commit = origin_of(data, spec.methods, spec.matchings)
    except ValueError as error:
        print(f'suite_part: {error}', file=sys.stderr)
        return 2
    commit = commit or args.commit
    command = command or args.command
    if not commit or not command:
        print('suite_part: the file does not say which command and commit computed it: '
              'give --command and --commit', file=sys.stderr)
        return 2
    invocation = 'python benchmarks/suite_part.py ' + ' '.join(
        shlex.quote(a) for a in (argv if argv is not None else sys.argv[1:]))
    timing = 'the run took' if seconds == data.get('wall_time_s') else \
        'its solves took'
    source = Path(args.results)
    in_place = (source if source.is_dir() else source.parent).resolve() == \
        Path(args.out).resolve()
    how = 'labelled with that command and commit' if in_place else \
        f'taken unchanged from {args.results} (as that run wrote it)'
    origin = (f'The {", ".join(spec.methods)} records with {", ".join(spec.matchings)} '
              f'matching of `{command}` (commit {commit}; {timing} {seconds / 60:.1f} min), '
              f'{len(records)} solves, {spec.seeds} seeds per cell, {how} by '
              f'`{invocation}`.')
    table = report.write_report(args.out, spec, records, seconds, command, commit=commit,
                                origin=origin)
    print(table)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
