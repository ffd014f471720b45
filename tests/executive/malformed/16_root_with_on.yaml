name: rooton
version: 1
robot: {backend: mock}
root:
  outcomes: [succeeded, failed]
  on: {failed: succeeded}
  states:
    a: {skill: wait}
# expect: {file}:6:3: root: the root state takes no 'on' (it has no siblings to go to); put it on a child state
