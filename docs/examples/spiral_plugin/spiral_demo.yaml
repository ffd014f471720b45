# Uses the plugin skill on the mock robot: the virtual wall has no hole, so the search ends
# 'not_found' and the mission backs off.
name: spiral_demo
version: 1
robot:
  backend: mock
  settings:
    mock:
      wall: {point_m: [0.45, 0.0, 0.0], normal: [-1.0, 0.0, 0.0], stiffness_npm: 20000}
root:
  outcomes: [succeeded, failed]
  states:
    touch:
      skill: move_relative
      params: {offset_m: [0, 0, 0.1], speed_mps: 0.02, stop_on_force_n: 4}
      on: {contact: search, succeeded: failed}
    search:
      skill: spiral_search
      params: {max_radius_m: 0.003}
      timeout_s: 30
      on: {found: succeeded, not_found: back_off}
    back_off:
      skill: move_relative
      params: {offset_m: [0, 0, -0.03]}
      on: {succeeded: failed, contact: failed}
