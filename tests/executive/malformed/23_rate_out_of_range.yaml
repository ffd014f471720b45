name: rate
version: 1
robot: {backend: mock, rate_hz: 1000}
root:
  outcomes: [succeeded, failed]
  states:
    a: {skill: wait}
# expect: {file}:3:33: robot.rate_hz: expected a value at most 500 Hz, found 1000
