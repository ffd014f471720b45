name: interrupt
version: 1
robot: {backend: mock}
root:
  outcomes: [succeeded, failed]
  states:
    guarded:
      parallel:
        motion: {skill: wait, on: {succeeded: done}}
        watch: {skill: force_watchdog, on: {tripped: failed}}
      outcomes: [done, failed]
      done_when: all
      interrupt_on: [tripped]
      on: {done: succeeded}
# expect: {file}:13:21: interrupt_on: 'tripped' is not an outcome of 'guarded'; its outcomes: done, failed
