name: ptype
version: 1
robot: {backend: mock}
root:
  outcomes: [succeeded, failed]
  states:
    a: {skill: wait, params: {duration_s: soon}}
# expect: {file}:7:43: state 'a' (skill 'wait'): params.duration_s: expected a number (s), found 'soon'
