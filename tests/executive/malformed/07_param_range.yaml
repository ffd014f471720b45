name: prange
version: 1
robot: {backend: mock}
root:
  outcomes: [succeeded, failed]
  states:
    a:
      skill: move_relative
      params:
        offset_m: [0, 0, 0.05]
        speed_mps: -0.1
      on: {contact: failed}
# expect: {file}:11:20: state 'a' (skill 'move_relative'): params.speed_mps: expected a value greater than 0 m/s, found -0.1
