name: target
version: 1
robot: {backend: mock}
root:
  outcomes: [succeeded, failed]
  states:
    a: {skill: wait, on: {succeeded: retreat}}
    retract: {skill: wait}
# expect: {file}:5:13: outcome 'succeeded' of the root state is declared but no state in it leads to it
# expect: {file}:7:38: on.succeeded: target 'retreat' of skill 'wait' in 'a' does not exist (did you mean 'retract'?); sibling states: a, retract; outcomes of the root state: succeeded, failed
# expect: {file}:8:5: state 'retract' is never entered: no state reachable in the root state leads to it (the first state is 'a')
