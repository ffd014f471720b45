name: timeout_nowhere
version: 1
robot: {backend: mock}
root:
  outcomes: [succeeded]
  states:
    block:
      states:
        a: {skill: wait, on: {succeeded: done, failed: done}}
      outcomes: [done]
      timeout_s: 2
      on: {done: succeeded}
# expect: {file}:11:18: timeout_s: sequence state 'block' can time out but 'timeout' leads nowhere: wire 'timeout' (or 'failed') in its 'on' (sibling states: block; outcomes of the root state: succeeded)
