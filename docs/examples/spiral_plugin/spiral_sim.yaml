# Uses the plugin skill in the simulated charging cell: locate the port from its tag, touch the
# closed cover at the touch point, then spiral over it. The cover is shut, so the search must
# find no hole ('not_found'): the mission backs off and succeeds. A 'found' would mean the tool
# slipped off the cover: a failure.
#   chargehand run docs/examples/spiral_plugin/spiral_sim.yaml --seed 3
name: spiral_sim
version: 1
robot:
  backend: sim
  rate_hz: 125
limits:
  max_force_n: 150
  workspace_m: {min_m: [0.2, -0.3, 0.1], max_m: [0.85, 0.5, 0.8]}
root:
  outcomes: [succeeded, failed]
  states:
    survey:
      skill: move_joints
      params: {q_rad: [3.404, -2.1074, 2.2328, -3.267, -1.8332, 0.0], speed_radps: 0.5}
      on: {succeeded: locate}
    locate:
      skill: locate_port
      params:
        tag:
          template: ../../../missions/assets/ev_tag_template.png
          tag_size_mm: [34.0, 24.0]
          camera2flange: ../../../missions/assets/sim_camera2flange.yaml
          tag2port: {translation_m: [-0.017, -0.012, -0.0047], rotvec_rad: [0.0, 0.0, 0.0]}
        frames: 2
        zero_ft: true
      on: {found: approach, not_found: failed}
    approach:
      skill: approach
      params: {point_m: [0.0, 0.025], cover_face_z_m: -0.0045, standoff_m: 0.03, speed_mps: 0.1}
      on: {succeeded: touch}
    touch:
      skill: move_relative
      params: {offset_m: [0, 0, 0.05], speed_mps: 0.01, stop_on_force_n: 4}
      on: {contact: search, succeeded: failed}
    search:
      skill: spiral_search
      params: {max_radius_m: 0.003}
      timeout_s: 30
      on: {found: failed, not_found: back_off}
    back_off:
      skill: move_relative
      params: {offset_m: [0, 0, -0.05]}
      on: {succeeded: succeeded, contact: failed}
