name: twokinds
version: 1
robot: {backend: mock}
root:
  outcomes: [succeeded, failed]
  states:
    a:
      skill: wait
      states: {b: {skill: wait}}
# expect: {file}:9:7: state 'a': 'skill' and 'states' cannot be combined; a state is one kind
