name: limits_clash
version: 1
robot: {backend: mock}
limits: {max_force_n: 20, max_tcp_speed_mps: 0.05}
root:
  outcomes: [succeeded, failed]
  states:
    touch:
      skill: move_relative
      params: {offset_m: [0, 0, 0.05], speed_mps: 0.1, stop_on_force_n: 25}
      on: {succeeded: succeeded, contact: succeeded}
# expect: {file}:10:51: state 'touch' (skill 'move_relative'): params.speed_mps: 0.1 m/s exceeds limits.max_tcp_speed_mps = 0.05 m/s; the hardware would refuse the move
# expect: {file}:10:73: state 'touch' (skill 'move_relative'): params.stop_on_force_n: 25 N is not below limits.max_force_n = 20 N; the protective stop would trip first
