name: initial
version: 1
robot: {backend: mock}
root:
  outcomes: [succeeded, failed]
  states:
    block:
      initial: strat
      states:
        start: {skill: wait}
      outcomes: [succeeded, failed]
# expect: {file}:8:16: initial: state 'strat' is not a child of 'block' (did you mean 'start'?); children: start
