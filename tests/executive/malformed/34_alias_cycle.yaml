name: cycle
version: 1
robot: {backend: mock}
blackboard:
  loop: &loop [1, *loop]
root:
  outcomes: [succeeded, failed]
  states:
    a: {skill: wait}
# expect: {file}:5:19: expected a finite document, found an alias that contains itself
