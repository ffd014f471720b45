name: backend
version: 1
robot: {backend: mok}
root:
  outcomes: [succeeded, failed]
  states:
    a: {skill: wait}
# expect: {file}:3:18: robot.backend: backend 'mok' is not installed (did you mean 'mock'?); installed backends: mock
