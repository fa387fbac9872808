# Parameters of the irl_msd_ros nodes, as `ros2 launch irl_msd_ros irl_msd.launch.py`
# passes them (params_file:=PATH to use a copy).  Every value here is the node's
# default (test/test_launch.py checks it); task_file, output and the inference node's
# demonstrations_durability are set by launch arguments.  `ros2 param describe` shows
# the same descriptions and ranges.

/**/demonstrator:
  ros__parameters:
    # Demonstrations to publish (per loop) (default 7)
    num_demos: 7
    # Seconds between demonstrations (default 0.2)
    period: 0.2
    # Random seed of the demonstrations (default 0)
    seed: 0
    # Keep publishing new demonstrations (default False)
    loop: false
    # Also play each demonstration on demonstrated_joint_states at 1/dt (default False)
    stream_joint_states: false
    # Hold the first demonstration until a subscriber on demonstrations has matched (a
    # volatile one receives nothing published before it matched) (default True)
    wait_for_subscribers: true

/**/inference:
  ros__parameters:
    # Demonstrations needed before the first solve (default 2)
    min_demos: 2
    # Ring buffer size: older demonstrations are dropped (default 1000)
    max_demos: 1000
    # Frame of goal_markers (default 'world')
    frame_id: 'world'
    # Seconds between diagnostics when nothing changes (default 1.0)
    diagnostics_period: 1.0
    # Inference method: msd-reg (IRL-MSD with a fixed reference policy), msd-acl (IRL-MSD
    # learning action costs) or maxcausalent (the MaxCausalEnt-IRL baseline) (default
    # 'msd-reg')
    method: 'msd-reg'
    # What is matched (thesis eq. 4.8): task (the marginals of the task-space positions y =
    # P x), positions (of the joint positions) or full (positions and velocities) (default
    # 'task')
    matching: 'task'
    # Variance of the reference policy q0 = N(0, sigma0^2 I): the regulariser of msd-reg
    # and msd-acl (the initial policy of msd-acl), in squared action units; 0 = 1000
    # times the dynamics noise in action units (velocity variance per step / dt^2: 1e5 on
    # the built-in task), so that the answer does not depend on the units, and the
    # reference noise per second not on the sampling rate [msd-reg, msd-acl] (default
    # 0.0)
    sigma0_sq: 0.0
    # Weight of the policy KL, the temperature of the soft policy [msd-reg, msd-acl]
    # (default 1.0)
    alpha: 1.0
    # Step rule of the fixed-point iteration: '' (the method's default: anderson for
    # msd-reg, literal for msd-acl), literal, fixed, adaptive or anderson [msd-reg, msd-acl]
    # (default '')
    step: ''
    # Solve the mean part of msd-reg exactly (LQ tracking, docs/math.md section 5) and
    # iterate the covariance part only; false iterates both as in the thesis' Algorithm 1
    # [msd-reg] (default True)
    exact_mean: true
    # Steps whose covariance msd-reg matches: critical (the funnels of the demonstrations'
    # task-space spread, the bends of their mean path and support_margin steps either side;
    # the next 2 steps either side with weight 0.1, 0.1 (beside a funnel only where their
    # spread lies within 5 sampling standard deviations of the funnel's), the others with
    # off_support_weight) or all (the thesis); the means are matched at every step, with
    # task and positions matching each with the larger of 0.1 and its covariance weight;
    # needs exact_mean (docs/math.md section 5) [msd-reg] (default 'critical')
    support: 'critical'
    # With support critical: the steps either side of each critical step whose covariance is
    # matched too (a funnel found from samples can sit a step off its via point); beside a
    # funnel, a margin step whose spread lies more than 2 sampling standard deviations above
    # the funnel's gets the shoulder's weight [msd-reg] (default 1)
    support_margin: 1
    # With support critical: the weight of the covariance match at the other steps, relative
    # to 1 on the support (small, not zero: a via point whose funnel is missed still gets
    # state cost) [msd-reg] (default 0.001)
    off_support_weight: 0.001
    # How the state cost is kept positive definite: smooth (continuously differentiable,
    # converges at every horizon) or hard (the thesis' eigenvalue floor) [msd-reg, msd-acl]
    # (default 'smooth')
    clip: 'smooth'
    # Clip level of the state cost, relative to the target precision: the whitened
    # eigenvalue of the smooth clip, or the floor of the hard clip as a fraction of the
    # largest target precision of the step [msd-reg, msd-acl] (default 0.001)
    clip_level: 0.001
    # Step of each msd-acl update: the weight of the new state terms against the KL to
    # the previous policy (1 = the thesis; a smaller step follows the path to the answer
    # more closely and needs more iterations; the fixed rule's damping multiplies it;
    # docs/math.md section 6); 0 = the matching's default (0.25 for task, 0.25 for
    # positions, 1 for full) [msd-acl] (default 0.0)
    acl_step: 0.0
    # Step of the fixed rule, first step of the adaptive rule [msd-reg, msd-acl] (default
    # 0.05)
    damping: 0.05
    # Adaptive rule: below this step take a damped fallback step [msd-reg, msd-acl] (default
    # 0.01)
    min_step: 0.01
    # Anderson rule: number of past iterates it combines [msd-reg, msd-acl] (default 10)
    anderson_depth: 10
    # Anderson rule: damping of the map it accelerates [msd-reg, msd-acl] (default 0.3)
    anderson_mixing: 0.3
    # Iteration limit of one solve; 0 = the method default (1000 for msd-reg and msd-acl,
    # 10000 for maxcausalent) (default 0)
    max_iterations: 0
    # Convergence tolerance: the solve stops when the learned reward would change by less
    # than this, relatively (docs/math.md section 6) (default 1e-06)
    tolerance: 1.0e-06
    # Initial gradient step of MaxCausalEnt-IRL [maxcausalent] (default 0.0001)
    learning_rate: 0.0001
    # Number of RBF bumps in time for MaxCausalEnt-IRL; 0 = one parameter set per step
    # [maxcausalent] (default 0)
    basis: 0
    # Estimator of the per-step target covariances from demonstrations: sample (unbiased
    # sample covariance) or oas (correlations shrunk toward zero by the OAS formula)
    # (default 'sample')
    covariance: 'sample'
    # A goal direction whose weight is below this fraction of the largest weight over all
    # steps stays at the demonstrated mean; a step below it in every direction has no goal
    # (NaN) (default 0.001)
    goal_threshold: 0.001
    # A goal direction whose goal lies farther than this many extents of the demonstrations
    # (the diagonal of the box their mean path spans, plus their largest standard deviation)
    # from the demonstrated mean stays at the mean: the data fix a push there, not a goal
    # (docs/math.md section 8) (default 2.0)
    goal_reach: 2.0

/**/controller:
  ros__parameters:
    # Seed of the plant noise (default 0)
    seed: 0
    # Control steps per second; 0 = as fast as possible (default 10.0)
    rate: 10.0

/**/recorder:
  ros__parameters:
    # History depth of the recording subscriptions (default 1000)
    depth: 1000
