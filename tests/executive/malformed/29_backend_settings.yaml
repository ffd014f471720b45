name: settings
version: 1
robot:
  backend: mock
  settings:
    mock:
      tcp_offset: 0.2
root:
  outcomes: [succeeded, failed]
  states:
    a: {skill: wait}
# expect: {file}:7:7: unknown setting 'tcp_offset' in robot.settings.mock (did you mean 'tcp_offset_m'?); allowed: home_q_rad, tcp_offset_m, force_noise_n, torque_noise_nm, wall, telemetry_every
