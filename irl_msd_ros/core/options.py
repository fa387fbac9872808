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
The solver configuration: every inference option, its default, range and description.

This module is the one home of the options shared by the command line (``irl-msd``), the
inference node and the evaluation suite.  :data:`PARAMETERS` lists them;
:class:`SolverConfig` holds one complete, validated set, built from any mapping with
:meth:`SolverConfig.from_mapping` (unknown names and invalid values raise ``ValueError``
naming the parameter; nothing is half-applied).  The CLI derives its flags and the node
its parameter declarations (type, description, range) from :data:`PARAMETERS`, so the two
cannot disagree.

The defaults were chosen on the evaluation suite (``irl-msd evaluate``, README section
"Evaluation suite"), not on the built-in task alone.
"""

from dataclasses import dataclass, field, fields, replace
import math

from irl_msd_ros.core.extraction import (
    GOAL_REACH, MEAN_MATCH_FLOOR, SUPPORT_MARGIN_Z, SUPPORT_SHOULDER, SUPPORT_SHOULDER_Z)
from irl_msd_ros.core.steps import RULES

METHODS = ('msd-reg', 'msd-acl', 'maxcausalent')
MSD_METHODS = ('msd-reg', 'msd-acl')
STEP_RULES = tuple(RULES)
"""Step rules of the MSD fixed-point iteration (the registry of :mod:`irl_msd_ros.core.steps`)."""
DEFAULT_STEP = {'msd-reg': 'anderson', 'msd-acl': 'literal'}
"""The step rule used when ``step`` is ``''``."""
STEPS_OF_METHOD = {'msd-reg': STEP_RULES, 'msd-acl': ('literal', 'fixed')}
DEFAULT_MAX_ITERATIONS = {'msd-reg': 1000, 'msd-acl': 1000, 'maxcausalent': 10000}
"""The iteration limit used when ``max_iterations`` is 0."""
DEFAULT_ACL_STEP = {'task': 0.25, 'positions': 0.25, 'full': 1.0}
"""MSD-ACL's step per matching, used when ``acl_step`` is 0.  Chosen on the evaluation
suite (README, "Defaults chosen on the suite"): 0.25 makes no task- or positions-matching
cell worse than the thesis' 1 and most better; with full matching it makes most cells
worse, with the suite's 300 iterations as with 1200, so there the thesis' step stays."""
SIGMA0_NOISE_RATIO = 1e3
"""With ``sigma0_sq`` 0 (the default), ``sigma0^2`` is this times the dynamics noise in
action units (:attr:`~irl_msd_ros.core.containers.LinearGaussianDynamics.action_noise`): the
reference policy moves the velocities per step this many times as much as the dynamics
noise does.  1e3 is the ratio of the thesis-task default it replaces (``sigma0^2 = 1e5``
against 100 there), so the built-in task and the 7-joint arm solve as before; a fixed
``sigma0^2`` made the answer depend on the units and the sampling rate (the built-in task
in millimetres: a controller 500x worse than the expert; at 100 Hz 45% worse on exact
statistics; README, "Units and sampling rate")."""
CLIP_MODES = ('smooth', 'hard')
MATCHINGS = ('task', 'positions', 'full')
"""What the demonstrated distributions are matched on (:func:`irl_msd.matching_matrix`)."""
SUPPORTS = ('all', 'critical')
"""The steps whose covariance MSD-REG matches (docs/math.md section 5)."""
COVARIANCE_ESTIMATORS = ('sample', 'oas')
"""Estimators of the per-step target covariances (:mod:`irl_msd_ros.core.targets`)."""


@dataclass(frozen=True)
class Parameter:
    """One option: name, typed default, description and admissible values."""

    name: str
    default: object
    description: str
    choices: tuple = ()
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    """``low`` itself is not admissible (a positive quantity)."""
    methods: tuple = METHODS
    """The methods that read it (the others ignore it)."""

    @property
    def kind(self) -> type:
        """``bool``, ``int``, ``float`` or ``str``."""
        return type(self.default)

    @property
    def flag(self) -> str:
        """Return the command-line flag, ``--sigma0-sq`` for ``sigma0_sq``."""
        return '--' + self.name.replace('_', '-')

    def coerce(self, value):
        """
        Check ``value`` against type, choices and range.

        :return: the value as this parameter's type (an ``int`` is accepted for a float).
        :raises ValueError: naming the parameter and the admissible values.
        """
        kind = self.kind
        if kind is bool:
            if not isinstance(value, bool):
                raise ValueError(f'{self.name}: expected true or false, got {value!r}')
            return value
        if kind is str:
            if not isinstance(value, str):
                raise ValueError(f'{self.name}: expected a string, got {value!r}')
            if self.choices and value not in self.choices:
                shown = ', '.join(repr(c) for c in self.choices)
                raise ValueError(f'{self.name}: {value!r} is not one of {shown}')
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f'{self.name}: expected a number, got {value!r}')
        if kind is int:
            if isinstance(value, float) and not value.is_integer():
                raise ValueError(f'{self.name}: expected an integer, got {value!r}')
            value = int(value)
        else:
            value = float(value)
            if not math.isfinite(value):
                raise ValueError(f'{self.name}: must be finite, got {value!r}')
        if self.low is not None and (value < self.low or (self.low_open and value == self.low)):
            raise ValueError(f'{self.name}: must be {self.range_text()}, got {value!r}')
        if self.high is not None and value > self.high:
            raise ValueError(f'{self.name}: must be {self.range_text()}, got {value!r}')
        return value

    def range_text(self) -> str:
        """``'in (0, 1]'``-style text of the admissible range."""
        left = '(' if self.low_open else '['
        low = '-inf' if self.low is None else f'{self.low:g}'
        high = 'inf' if self.high is None else f'{self.high:g}'
        return f'in {left}{low}, {high}]' if self.high is not None else (
            f'> {low}' if self.low_open else f'>= {low}')

    def help_text(self) -> str:
        """Return description and default (``--help``, ``ros2 param describe``)."""
        default = repr(self.default) if self.kind is str else self.default
        used = '' if self.methods == METHODS else f' [{", ".join(self.methods)}]'
        return f'{self.description}{used} (default {default})'


PARAMETERS = (
    Parameter('method', 'msd-reg', 'Inference method: msd-reg (IRL-MSD with a fixed '
              'reference policy), msd-acl (IRL-MSD adding each update to the state terms: '
              "the thesis' learning of action costs) or maxcausalent (the MaxCausalEnt-IRL "
              'baseline)', choices=METHODS),
    Parameter('matching', 'task', 'What is matched (thesis eq. 4.8): task (the marginals of '
              'the task-space positions y = P x), positions (of the joint positions) or full '
              '(positions and velocities)', choices=MATCHINGS),
    Parameter('sigma0_sq', 0.0, 'Variance of the reference policy q0 = N(0, sigma0^2 I): '
              'the regulariser of msd-reg and msd-acl (the initial policy of msd-acl), in '
              'squared action units; 0 = '
              f'{SIGMA0_NOISE_RATIO:g} times the dynamics noise in action units (velocity '
              'variance per step / dt^2: 1e5 on the built-in task), so that the answer does '
              'not depend on the units, and the reference noise per second not on the '
              'sampling rate',
              low=0.0, high=1e12, methods=MSD_METHODS),
    Parameter('alpha', 1.0, 'Weight of the policy KL, the temperature of the soft policy',
              low=0.0, low_open=True, high=1e6, methods=MSD_METHODS),
    Parameter('step', '', "Step rule of the fixed-point iteration: '' (the method's "
              'default: anderson for msd-reg, literal for msd-acl), literal, fixed, '
              'adaptive or anderson', choices=('',) + STEP_RULES, methods=MSD_METHODS),
    Parameter('exact_mean', True, 'Solve the mean part of msd-reg exactly (LQ tracking, '
              'docs/math.md section 5) and iterate the covariance part only; false '
              "iterates both as in the thesis' Algorithm 1", methods=('msd-reg',)),
    Parameter('support', 'critical', 'Steps whose covariance msd-reg matches: critical (the '
              "funnels of the demonstrations' task-space spread, the bends of their mean "
              'path and support_margin steps either side; the next '
              f'{len(SUPPORT_SHOULDER)} steps either side with weight '
              f'{", ".join(f"{w:g}" for w in SUPPORT_SHOULDER)} (beside a funnel only '
              f'where their spread lies within {SUPPORT_SHOULDER_Z:g} sampling standard '
              "deviations of the funnel's), the others with "
              'off_support_weight) or all (the thesis); the means are matched at every '
              'step, with task and positions matching each with the larger of '
              f'{MEAN_MATCH_FLOOR:g} and its covariance weight; needs exact_mean '
              '(docs/math.md section 5)',
              choices=SUPPORTS,
              methods=('msd-reg',)),
    Parameter('support_margin', 1, 'With support critical: the steps either side of each '
              'critical step whose covariance is matched too (a funnel found from samples '
              'can sit a step off its via point); beside a funnel, a margin step whose '
              f'spread lies more than {SUPPORT_MARGIN_Z:g} sampling standard deviations '
              "above the funnel's gets the shoulder's weight", low=0, high=50,
              methods=('msd-reg',)),
    Parameter('off_support_weight', 1e-3, 'With support critical: the weight of the '
              'covariance match at the other steps, relative to 1 on the support (small, not '
              'zero: a via point whose funnel is missed still gets state cost)',
              low=0.0, high=1.0, methods=('msd-reg',)),
    Parameter('clip', 'smooth', 'How the state cost is kept positive definite: smooth '
              '(continuously differentiable, converges at every horizon) or hard (the '
              "thesis' eigenvalue floor)", choices=CLIP_MODES, methods=MSD_METHODS),
    Parameter('clip_level', 1e-3, 'Clip level of the state cost, relative to the target '
              'precision: the whitened eigenvalue of the smooth clip, or the floor of the '
              'hard clip as a fraction of the largest target precision of the step',
              low=0.0, low_open=True, high=0.25, methods=MSD_METHODS),
    Parameter('acl_step', 0.0, 'Step of each msd-acl update: the weight of the new state '
              'terms against the KL to the previous policy (1 = the thesis; a smaller step '
              'follows the path to the answer more closely and needs more iterations; the '
              "fixed rule's damping multiplies it; docs/math.md section 6); 0 = the "
              "matching's default (" + ', '.join(
                  f'{step:g} for {matching}' for matching, step in DEFAULT_ACL_STEP.items())
              + ')', low=0.0, high=1e3, methods=('msd-acl',)),
    Parameter('damping', 0.05, 'Step of the fixed rule, first step of the adaptive rule',
              low=0.0, low_open=True, high=1.0, methods=MSD_METHODS),
    Parameter('min_step', 0.01, 'Adaptive rule: below this step take a damped fallback '
              'step', low=0.0, low_open=True, high=1.0, methods=MSD_METHODS),
    Parameter('anderson_depth', 10, 'Anderson rule: number of past iterates it combines',
              low=1, high=100, methods=MSD_METHODS),
    Parameter('anderson_mixing', 0.3, 'Anderson rule: damping of the map it accelerates',
              low=0.0, low_open=True, high=1.0, methods=MSD_METHODS),
    Parameter('max_iterations', 0, 'Iteration limit of one solve; 0 = the method default '
              '(1000 for msd-reg and msd-acl, 10000 for maxcausalent)', low=0, high=10**7),
    Parameter('tolerance', 1e-6, 'Convergence tolerance: the solve stops when the learned '
              'reward would change by less than this, relatively (docs/math.md section 6)',
              low=0.0, low_open=True, high=1.0),
    Parameter('learning_rate', 1e-4, 'Initial gradient step of MaxCausalEnt-IRL',
              low=0.0, low_open=True, high=1e6, methods=('maxcausalent',)),
    Parameter('basis', 0, 'Number of RBF bumps in time for MaxCausalEnt-IRL; 0 = one '
              'parameter set per step', low=0, high=10000, methods=('maxcausalent',)),
    Parameter('covariance', 'sample', 'Estimator of the per-step target covariances from '
              'demonstrations: sample (unbiased sample covariance) or oas (correlations '
              'shrunk toward zero by the OAS formula)', choices=COVARIANCE_ESTIMATORS),
    Parameter('goal_threshold', 1e-3, 'A goal direction whose weight is below this fraction '
              'of the largest weight over all steps stays at the demonstrated mean; a step '
              'below it in every direction has no goal (NaN)', low=0.0, high=1.0),
    Parameter('goal_reach', GOAL_REACH, 'A goal direction whose goal lies farther than this '
              'many extents of the demonstrations (the diagonal of the box their mean path '
              'spans, plus their largest standard deviation) from the demonstrated mean '
              'stays at the mean: the data fix a push there, not a goal (docs/math.md '
              'section 8)', low=0.0, low_open=True, high=1e6),
)
"""Every option, in the order the CLI and the node list them."""

BY_NAME = {p.name: p for p in PARAMETERS}


@dataclass(frozen=True)
class SolverConfig:
    """One complete, validated set of options (field docs: :data:`PARAMETERS`)."""

    method: str = BY_NAME['method'].default
    matching: str = BY_NAME['matching'].default
    sigma0_sq: float = BY_NAME['sigma0_sq'].default
    alpha: float = BY_NAME['alpha'].default
    step: str = BY_NAME['step'].default
    exact_mean: bool = BY_NAME['exact_mean'].default
    support: str = BY_NAME['support'].default
    support_margin: int = BY_NAME['support_margin'].default
    off_support_weight: float = BY_NAME['off_support_weight'].default
    clip: str = BY_NAME['clip'].default
    clip_level: float = BY_NAME['clip_level'].default
    acl_step: float = BY_NAME['acl_step'].default
    damping: float = BY_NAME['damping'].default
    min_step: float = BY_NAME['min_step'].default
    anderson_depth: int = BY_NAME['anderson_depth'].default
    anderson_mixing: float = BY_NAME['anderson_mixing'].default
    max_iterations: int = BY_NAME['max_iterations'].default
    tolerance: float = BY_NAME['tolerance'].default
    learning_rate: float = BY_NAME['learning_rate'].default
    basis: int = BY_NAME['basis'].default
    covariance: str = BY_NAME['covariance'].default
    goal_threshold: float = BY_NAME['goal_threshold'].default
    goal_reach: float = BY_NAME['goal_reach'].default
    extras: dict = field(default_factory=dict, compare=False, repr=False)
    """Core-only settings that are not user parameters (tests use them)."""

    def __post_init__(self):
        for item in fields(self):
            if item.name == 'extras':
                continue
            object.__setattr__(self, item.name,
                               BY_NAME[item.name].coerce(getattr(self, item.name)))
        if self.method in MSD_METHODS and self.step and \
                self.step not in STEPS_OF_METHOD[self.method]:
            raise ValueError(f'step: {self.step!r} is not available for {self.method} '
                             f'(use one of {", ".join(STEPS_OF_METHOD[self.method])})')

    @classmethod
    def from_mapping(cls, values: dict, base: 'SolverConfig | None' = None) -> 'SolverConfig':
        """
        Build a configuration from ``values`` over ``base`` (default: the defaults).

        :raises ValueError: on an unknown name or an invalid value (the message names it).
        """
        unknown = sorted(set(values) - set(BY_NAME))
        if unknown:
            raise ValueError(f'unknown option(s): {", ".join(unknown)}')
        return replace(base or cls(), **values)

    def to_mapping(self) -> dict:
        """Every option by name."""
        return {p.name: getattr(self, p.name) for p in PARAMETERS}

    @property
    def step_rule(self) -> str:
        """Return the step rule in effect (``step`` or the method's default)."""
        return self.step or DEFAULT_STEP.get(self.method, '')

    @property
    def iteration_limit(self) -> int:
        """Return the iteration limit in effect (``max_iterations`` or the method's default)."""
        return self.max_iterations or DEFAULT_MAX_ITERATIONS[self.method]

    @property
    def acl_step_in_effect(self) -> float:
        """Return MSD-ACL's step in effect (``acl_step`` or the matching's default)."""
        return self.acl_step or DEFAULT_ACL_STEP[self.matching]

    def reference_variance(self, dynamics) -> float:
        """
        Return ``sigma0^2`` in effect on ``dynamics`` (squared action units).

        ``sigma0_sq``, or if that is 0 :data:`SIGMA0_NOISE_RATIO` times
        ``dynamics.action_noise``.

        :raises ValueError: for 0 on dynamics without noise on the actuated coordinates.
        """
        if self.sigma0_sq:
            return self.sigma0_sq
        noise = dynamics.action_noise
        if not noise > 0.0:
            raise ValueError('sigma0_sq: 0 takes the reference variance from the dynamics '
                             'noise on the actuated coordinates (velocity_variance), and '
                             'this task has none: set sigma0_sq to a positive variance')
        # 12 significant digits: the built-in task's 1000 x 1.0 / 0.1^2 is 1e5 to the bit,
        # as the fixed default was, instead of 99999.99999999999
        return float(f'{SIGMA0_NOISE_RATIO * noise:.12g}')

    @property
    def uses_exact_mean(self) -> bool:
        """Whether the solve uses the split formulation (msd-reg with ``exact_mean``)."""
        return self.method == 'msd-reg' and self.exact_mean
