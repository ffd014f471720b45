name: unwired
version: 1
robot: {backend: mock}
root:
  outcomes: [succeeded, failed]
  states:
    touch:
      skill: move_relative
      params: {offset_m: [0, 0, 0.05], stop_on_force_n: 5}
# expect: {file}:8:7: outcome 'contact' of skill 'move_relative' in 'touch' is not wired: add 'contact: <target>' to its 'on' (sibling states: touch; outcomes of the root state: succeeded, failed)
