# The built-in demonstrator task: the thesis' evaluation task (Arenz 2014, ch. 5) with
# the parameters the thesis does not state fixed as in docs/math.md section 12.
# Expert (time-varying LQR) expected reward: -66129.52.
joints: 3
dt: 0.1
horizon: 50
action_cost: 0.01
position_variance: 0.05
velocity_variance: 1.0
initial_mean: [0, 0, 0, 0, 0, 0]
initial_variance: 0.01
projection:
  - [1, 1, 1]
  - [0.8660254, 0, -0.8660254]
  - [0.5, -1, 0.5]
via_points:
  - {step: 25, goal: [10, -5, 3], weight: 50000}
  - {step: 50, goal: [20, 5, -4], weight: 50000}
