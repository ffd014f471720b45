name: noskill
version: 1
robot: {backend: mock}
root:
  outcomes: [succeeded, failed]
  states:
    a: {skill: move_relativ, params: {offset_m: [0, 0, 0.01]}}
# expect: {file}:7:16: state 'a': unknown skill 'move_relativ' (did you mean 'move_relative'?); installed skills: force_watchdog, hold, move_joints, move_relative, move_to_pose, wait
