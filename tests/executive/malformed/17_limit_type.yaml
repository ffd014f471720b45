name: limits
version: 1
robot: {backend: mock}
limits:
  max_force_n: high
root:
  outcomes: [succeeded, failed]
  states:
    a: {skill: wait}
# expect: {file}:5:16: limits.max_force_n: expected a number (N), found 'high'
