name: many
version: 1
robot: {backend: mock}
root:
  outcomes: [succeeded, failed]
  states:
    a: {skill: wait, params: {duration_s: -1}}
    b: {skill: sleep}
    c: {skill: hold, params: {max_force_n: 0}, tiemout_s: 2}
# expect: {file}:7:43: state 'a' (skill 'wait'): params.duration_s: expected a value at least 0 s, found -1
# expect: {file}:8:16: state 'b': unknown skill 'sleep'; installed skills: force_watchdog, hold, move_joints, move_relative, move_to_pose, wait
# expect: {file}:9:44: state 'c' (skill 'hold'): params.max_force_n: expected a value greater than 0 N, found 0
# expect: {file}:9:48: skill state 'c': unknown key 'tiemout_s' (did you mean 'timeout_s'?); allowed: description, timeout_s, retry, on, skill, params
