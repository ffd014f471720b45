name: never
version: 1
robot: {backend: mock}
root:
  outcomes: [succeeded, failed, aborted]
  states:
    a: {skill: wait}
# expect: {file}:5:13: outcome 'aborted' of the root state is declared but no state in it leads to it
