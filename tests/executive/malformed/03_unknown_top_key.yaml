name: top
version: 1
robot: {backend: mock}
limts: {max_force_n: 50}
root:
  outcomes: [succeeded, failed]
  states:
    a: {skill: wait}
# expect: {file}:4:1: unknown key 'limts' (did you mean 'limits'?); allowed: name, version, description, robot, limits, blackboard, root
