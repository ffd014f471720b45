name: statekey
version: 1
robot: {backend: mock}
root:
  outcomes: [succeeded, failed]
  states:
    a:
      skill: wait
      timeout: 3
# expect: {file}:9:7: skill state 'a': unknown key 'timeout' (did you mean 'timeout_s'?); allowed: description, timeout_s, retry, on, skill, params
