name: onkey
version: 1
robot: {backend: mock}
root:
  outcomes: [succeeded, failed]
  states:
    a: {skill: wait, on: {suceeded: succeeded}}
# expect: {file}:7:27: on: 'suceeded' is not an outcome of skill 'wait' in 'a' (did you mean 'succeeded'?); its outcomes: succeeded, failed, preempted
