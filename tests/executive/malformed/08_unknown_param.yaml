name: pname
version: 1
robot: {backend: mock}
root:
  outcomes: [succeeded, failed]
  states:
    a: {skill: wait, params: {duration: 2}}
# expect: {file}:7:31: state 'a' (skill 'wait'): unknown parameter 'duration' in params (did you mean 'duration_s'?); allowed: duration_s
