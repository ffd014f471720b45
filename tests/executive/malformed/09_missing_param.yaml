name: pmissing
version: 1
robot: {backend: mock}
root:
  outcomes: [succeeded, failed]
  states:
    a: {skill: move_relative, params: {speed_mps: 0.01}, on: {contact: failed}}
# expect: {file}:7:39: state 'a' (skill 'move_relative'): missing required parameter 'offset_m' in params
