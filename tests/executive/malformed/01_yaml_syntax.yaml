name: bad_syntax
version: 1
robot: {backend: mock}
root:
  outcomes: [succeeded, failed
  states:
    a: {skill: wait}
# expect: {file}:6:9: YAML syntax error: expected ',' or ']', but got ':' (while parsing a flow sequence)
