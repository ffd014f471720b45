name: nokind
version: 1
robot: {backend: mock}
root:
  outcomes: [succeeded, failed]
  states:
    a: {params: {duration_s: 1}, on: {succeeded: succeeded}}
# expect: {file}:7:8: state 'a': expected one of the keys 'skill' (a skill state), 'states' (a sequence) or 'parallel' (a parallel state), found params, on
