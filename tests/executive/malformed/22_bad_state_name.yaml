name: names
version: 1
robot: {backend: mock}
root:
  outcomes: [succeeded, failed]
  states:
    TouchCover: {skill: wait}
# expect: {file}:7:5: state name: expected lower snake case (a-z, 0-9, _; starting with a letter), found 'TouchCover'
