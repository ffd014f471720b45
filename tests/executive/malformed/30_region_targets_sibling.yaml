name: region
version: 1
robot: {backend: mock}
root:
  outcomes: [succeeded, failed]
  states:
    both:
      parallel:
        left: {skill: wait, on: {succeeded: right}}
        right: {skill: wait, on: {succeeded: done}}
      outcomes: [done, failed]
      on: {done: succeeded}
# expect: {file}:9:45: on.succeeded: target 'right' of skill 'wait' in 'both/left' does not exist; sibling states: none (regions lead only to outcomes); outcomes of 'both': done, failed
