name: dup
version: 1
robot: {backend: mock}
root:
  outcomes: [succeeded, failed]
  states:
    pause: {skill: wait, on: {succeeded: pause2}}
    pause2: {skill: wait}
    pause: {skill: wait}
# expect: {file}:9:5: duplicate key 'pause' (first defined at line 7); keys and state names must be unique in their mapping
