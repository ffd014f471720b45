name: retry
version: 1
robot: {backend: mock}
root:
  outcomes: [succeeded, failed]
  states:
    a: {skill: wait, retry: {max_attempts: 2, on: [jammed]}}
# expect: {file}:7:51: retry.on: 'jammed' is not an outcome of skill 'wait' in 'a'; its outcomes: succeeded, failed
