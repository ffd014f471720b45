name: spin
version: 1
robot: {backend: mock}
root:
  outcomes: [succeeded, failed]
  states:
    first: {skill: wait, params: {duration_s: 0.5}, on: {succeeded: ping}}
    ping: {skill: hold, params: {duration_s: 0}, on: {succeeded: pong, force_limit: done}}
    pong: {skill: wait, params: {duration_s: 0}, on: {succeeded: ping}}
    done: {skill: wait, on: {succeeded: succeeded}}
# expect: {file}:8:5: states 'ping' -> 'pong' -> 'ping' form a cycle in which every state ends on its first tick (no state takes time): the run would spin until its time budget runs out; give one of them a duration or a way out of the cycle
