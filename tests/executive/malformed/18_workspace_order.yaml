name: ws
version: 1
robot: {backend: mock}
limits:
  workspace_m: {min_m: [0, 0, 0.5], max_m: [1, 1, 0.2]}
root:
  outcomes: [succeeded, failed]
  states:
    a: {skill: wait}
# expect: {file}:5:16: limits.workspace_m: expected min_m < max_m on every axis, found min_m=[0.0, 0.0, 0.5], max_m=[1.0, 1.0, 0.2]
