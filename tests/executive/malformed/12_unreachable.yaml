name: unreachable
version: 1
robot: {backend: mock}
root:
  outcomes: [succeeded, failed]
  states:
    a: {skill: wait}
    b: {skill: wait}
# expect: {file}:8:5: state 'b' is never entered: no state reachable in the root state leads to it (the first state is 'a')
