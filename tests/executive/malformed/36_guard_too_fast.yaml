name: guard_too_fast
version: 1
robot:
  backend: mock
  rate_hz: 125
  settings: {mock: {wall: {point_m: [0.55, 0.0, 0.0], normal: [-1.0, 0.0, 0.0], stiffness_npm: 200000}}}
limits: {max_force_n: 60, max_tcp_speed_mps: 0.5, max_tcp_accel_mps2: 1.0}
root:
  outcomes: [succeeded, failed]
  states:
    touch: {skill: move_relative, params: {offset_m: [0.1, 0, 0], frame: base, speed_mps: 0.2, stop_on_force_n: 10}, on: {contact: succeeded}}
# expect: {file}:11:91: state 'touch' (skill 'move_relative'): params.speed_mps: a guarded motion at 0.2 m/s stopping at 10 N travels 20.20 mm before it stops (the robot checks its guard every 1 ms; braking at 1 m/s^2); against the contact stiffness of 200000 N/m that is 4050 N, above limits.max_force_n = 60 N; use at most 0.0214 m/s
