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
Step rules of the IRL-MSD fixed-point iteration, one small class each.

An MSD problem (:mod:`irl_msd`) maps parameters ``theta`` (a flat vector: the state
terms of the reward) to an :class:`Evaluation` holding the *proposal* ``F(theta)``, the
parameters Algorithm 1 of the thesis would take next.  A step rule decides what to
evaluate instead (``docs/math.md`` section 6):

- :class:`Literal`: ``F(theta)`` itself (Algorithm 1 as printed).
- :class:`Fixed`: a damped step (``problem.damped(current, beta)``).
- :class:`Adaptive`: the damped step with ``beta`` chosen by backtracking so that the
  closed-form objective ``J`` does not increase, with a residual-reducing fallback where
  no step decreases ``J`` (clipping can make the proposal a non-descent direction).
- :class:`Anderson`: Anderson acceleration (type II) of the damped map, safeguarded by
  the fixed-point residual.

:data:`RULES` is the registry the solver configuration reads
(:data:`irl_msd_ros.core.options.STEP_RULES` is its keys).
"""

from dataclasses import dataclass

from irl_msd_ros.core.containers import FloatArray
import numpy as np


@dataclass
class Evaluation:
    """One evaluated iterate: its parameters, proposal and objective."""

    theta: FloatArray
    """The parameters, a flat vector."""
    proposal: FloatArray | None = None
    """``F(theta)``, same shape; ``None`` when the evaluation failed."""
    objective: float = np.inf
    """``J`` of the iterate (``inf`` when it failed)."""
    state_mismatch: float = np.inf
    """``sum_t KL(p_t || q_t)`` of the iterate."""
    error: str = ''
    """Why the evaluation failed (empty when it did not)."""
    payload: object = None
    """What the problem needs to build a result from this iterate."""
    residual: float | None = None
    """The problem's fixed-point residual, once computed (it is asked for repeatedly)."""


@dataclass(frozen=True)
class Outcome:
    """What a step rule did in one iteration."""

    trial: Evaluation
    step: float
    """The step size taken (1 for a literal or an accepted Anderson step)."""
    fallback: bool = False
    """The rule fell back to a safe damped step in this iteration."""


class Literal:
    """Algorithm 1 as printed: evaluate the proposal."""

    def __init__(self, config):
        del config

    def step(self, problem, current: Evaluation) -> Outcome:
        """Evaluate ``F(theta)``."""
        return Outcome(problem.evaluate(problem.damped(current, 1.0)), 1.0)


class Fixed:
    """A damped step with the configured ``damping``."""

    def __init__(self, config):
        self.beta = config.damping

    def step(self, problem, current: Evaluation) -> Outcome:
        """Evaluate the damped step."""
        return Outcome(problem.evaluate(problem.damped(current, self.beta)), self.beta)


class Adaptive:
    """Backtracking on ``J`` from the last accepted step (grows by 1.25, halves on a rejection)."""

    GROWTH = 1.25
    FALLBACK_MIN_STEP = 1e-4

    def __init__(self, config):
        self.damping = config.damping
        self.min_step = config.min_step
        self.beta = config.damping
        self.accepted = config.damping

    def step(self, problem, current: Evaluation) -> Outcome:
        """Largest ``beta`` (halving) whose step does not increase ``J``, else the fallback."""
        beta = self.beta
        tolerance = 1e-13 * abs(current.objective)
        while beta >= self.min_step:
            trial = problem.evaluate(problem.damped(current, beta))
            if trial.objective <= current.objective + tolerance:
                self.accepted = beta
                self.beta = min(1.0, self.GROWTH * beta)
                return Outcome(trial, beta)
            beta *= 0.5
        # No step decreases J: where clipping acts the proposal need not be a descent
        # direction, and near the fixed point the decrease falls below J's round-off.
        # Take the largest damped step of min(damping, last accepted) / 2^j that reduces
        # the fixed-point residual (or the smallest one tried).
        residual = problem.residual(current)
        beta = min(self.damping, self.accepted)
        while True:
            trial = problem.evaluate(problem.damped(current, beta))
            if trial.error or beta <= self.FALLBACK_MIN_STEP or \
                    problem.residual(trial) < residual:
                return Outcome(trial, beta, fallback=True)
            beta *= 0.5


class Anderson:
    """
    Anderson acceleration (type II) of the damped map ``theta + mixing (F(theta) - theta)``.

    The candidate combines the last ``depth`` damped images so that the combination of
    their residuals is smallest (least squares, Tikhonov-regularised), is made admissible
    by the problem (a positive semi-definite state cost) and is evaluated.  Safeguard: if
    it cannot be evaluated or its residual is more than twice the current one, the plain
    damped step is taken instead, the history is cleared and the mixing is halved (down
    to ``min_step``): a fallback means the damped map itself may not contract at this
    mixing (an outcome with ``fallback``).  It makes no monotonicity promise in ``J``.
    """

    REGULARISATION = 1e-10
    GROWTH_LIMIT = 2.0

    def __init__(self, config):
        self.depth = config.anderson_depth
        self.mixing = config.anderson_mixing
        self.min_mixing = min(config.min_step, config.anderson_mixing)
        # the last ``depth`` differences of damped images and of residuals, as the rows
        # of two ring buffers (their order does not matter to the least squares)
        self.dX: FloatArray | None = None
        self.dR: FloatArray | None = None
        self.count = 0
        self.last: tuple[FloatArray, FloatArray] | None = None

    def _clear(self) -> None:
        self.count = 0
        self.last = None

    def step(self, problem, current: Evaluation) -> Outcome:
        """One safeguarded Anderson step."""
        residual = problem.residual(current)
        r = problem.scaled(current.proposal - current.theta)
        damped = problem.damped(current, self.mixing)
        if self.last is None:
            self.last = (damped, r)
            return Outcome(problem.evaluate(damped), self.mixing)
        if self.dX is None or self.dX.shape[1] != r.size:
            self.dX = np.empty((self.depth, r.size))
            self.dR = np.empty((self.depth, r.size))
        row = self.count % self.depth
        np.subtract(damped, self.last[0], out=self.dX[row])
        np.subtract(r, self.last[1], out=self.dR[row])
        self.count += 1
        self.last = (damped, r)
        used = min(self.count, self.depth)
        dR, dX = self.dR[:used], self.dX[:used]
        normal = dR @ dR.T
        normal.flat[::used + 1] += self.REGULARISATION * max(float(np.trace(normal)), 1e-300)
        try:
            gamma = np.linalg.solve(normal, dR @ r)
        except np.linalg.LinAlgError:
            gamma = np.zeros(used)
        candidate = problem.admissible(damped - gamma @ dX)
        trial = problem.evaluate(candidate)
        if trial.error or not problem.residual(trial) <= self.GROWTH_LIMIT * residual:
            self._clear()
            step = self.mixing
            self.mixing = max(self.min_mixing, 0.5 * self.mixing)
            return Outcome(problem.evaluate(damped), step, fallback=True)
        return Outcome(trial, 1.0)


RULES = {'literal': Literal, 'fixed': Fixed, 'adaptive': Adaptive, 'anderson': Anderson}
"""Step rules by name."""
