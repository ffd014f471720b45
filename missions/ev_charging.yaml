# The EV charging mission (after Lv et al., "A Robotic Charging Scheme for Electric Vehicles
# Based on Monocular Vision and Force Perception"): locate the tag on the port cover, approach on
# the port axis, touch the cover, L-slide it open, align on the socket, SVM-gated insertion,
# hold while charging, retract. A force watchdog runs beside every contact phase; any failure
# and Ctrl-C end with the plug retracted.
#
#   chargehand run missions/ev_charging.yaml --seed 3
#
# Every number is here; the skills take them as parameters (`chargehand skills` documents each).
name: ev_charging
version: 1
description: Open the charging port cover and plug in, on the simulated UR5 cell.

robot:
  backend: sim
  rate_hz: 125
  settings:
    sim:
      randomization:
        enabled: true            # port +-10 mm, +-3 deg, cover tilt +-5 deg, sensor noise on
        port_position_m: 0.010
        port_orientation_deg: 3.0
        cover_tilt_deg: 5.0

limits:
  max_force_n: 150               # protective stop in the hardware layer
  max_torque_nm: 15
  max_tcp_speed_mps: 0.25
  max_tcp_accel_mps2: 1.0
  workspace_m: {min_m: [0.2, -0.3, 0.1], max_m: [0.85, 0.5, 0.8]}

# The charging port model (a property of the car, from its drawings), shared by the states
# below through YAML anchors. Port frame: origin at the socket opening, z into the socket,
# x right, y down; see docs/hardware.md.
blackboard: {}

x-port-model:
  tag: &tag
    template: assets/ev_tag_template.png
    tag_size_mm: [34.0, 24.0]
    detector: sift
    camera2flange: assets/sim_camera2flange.yaml     # chargehand calibrate hand-eye --sim
    tag2port: {translation_m: [-0.017, -0.012, -0.0047], rotvec_rad: [0.0, 0.0, 0.0]}
  cover_face_z_m: &cover_face -0.0045
  touch_point_m: &touch_point [0.0, 0.025]

root:
  outcomes: [succeeded, failed, preempted]
  states:
    open_cover:
      description: find the port, touch the cover and swing it open (re-locate once if it stays shut)
      retry: {max_attempts: 2, delay_s: 0.5, on: [cover_stuck]}
      on: {opened: insert, cover_stuck: recover, failed: recover, preempted: abort}
      outcomes: [opened, cover_stuck, failed]
      states:
        survey:
          skill: move_joints
          params: {q_rad: [3.404, -2.1074, 2.2328, -3.267, -1.8332, 0.0], speed_radps: 0.5}
          on: {succeeded: locate}
        locate:
          description: coarse estimate from the survey pose (the tag is seen obliquely, ~0.33 m away)
          skill: locate_port
          params: {tag: *tag, frames: 2, max_frames: 8, settle_s: 0.3, zero_ft: true, max_spread_mm: 5.0}
          on: {found: look, not_found: failed}
        look:
          description: move onto the estimated port axis, 0.12 m out, for a square-on second look
          skill: approach
          params: {point_m: [0.0, 0.0], cover_face_z_m: *cover_face, standoff_m: 0.115, speed_mps: 0.1}
          on: {succeeded: relocate}
        relocate:
          description: fine estimate (~0.2 deg, ~0.1 mm in simulation)
          skill: locate_port
          params: {tag: *tag, frames: 3, max_frames: 8, settle_s: 0.3, zero_ft: false, max_spread_mm: 2.0}
          on: {found: approach, not_found: failed}
        approach:
          skill: approach
          params: {point_m: *touch_point, cover_face_z_m: *cover_face, standoff_m: 0.05, speed_mps: 0.1}
          on: {succeeded: touch}
        touch:
          skill: touch_cover
          params:
            cover_face_z_m: *cover_face
            force_threshold_n: 5.0
            fast_speed_mps: 0.05
            contact_speed_mps: 0.02
            slow_zone_m: 0.01
            overshoot_m: 0.006
            compression_m: 0.0004
            max_correction_m: 0.005
            accel_mps2: 0.5
          on: {contact: slide, no_contact: failed}
        slide:
          skill: l_slide
          params:
            cover_face_z_m: *cover_face
            press_m: 0.0004
            press_speed_mps: 0.005
            slide_m: 0.04
            direction: right
            slide_speed_mps: 0.02
            back_off_m: 0.05
            probe_point_m: [0.0, -0.02]     # above the socket: the open cover is far from here
            probe_depth_m: 0.0015
            probe_force_n: 4.0
            speed_mps: 0.05
            slide_accel_mps2: 0.2
            accel_mps2: 0.5
          on: {opened: opened, cover_stuck: cover_stuck}

    insert:
      description: align on the socket and insert under the SVM gate, with a force watchdog
      parallel:
        plug_in:
          states:
            align:
              skill: align
              params: {pre_insert_m: 0.03, speed_mps: 0.05}
              on: {succeeded: push}
            push:
              skill: svm_insert
              params:
                target_depth_m: 0.0245
                free_step_m: 0.003
                contact_zone_m: 0.004
                step_m: 0.001
                step_speed_mps: 0.02
                step_accel_mps2: 0.5
                settle_ticks: 3
                average_ticks: 3
                correction_m: 0.0002
                contact_force_n: 2.0
                max_axial_force_n: 25.0
                relieve_m: 0.0005
                max_corrections: 25
                progress_m: 0.0005
                max_force_n: 80.0
                search_radius_m: 0.004   # flat on the face (the estimate off by more than the chamfer guides): spiral
              on: {inserted: done, jammed: failed, force_limit: failed}
          outcomes: [done, failed]
          on: {done: inserted}
        watchdog:
          skill: force_watchdog
          params: {max_force_n: 100.0, max_torque_nm: 8.0, hold_ticks: 2}
          on: {tripped: failed}
      outcomes: [inserted, failed]
      done_when: first
      on: {inserted: charge, failed: recover, preempted: abort}

    charge:
      skill: hold
      params: {duration_s: 2.0, max_force_n: 40.0}
      on: {succeeded: unplug, force_limit: recover, preempted: abort}

    unplug:
      skill: retract
      params: {distance_m: 0.08, speed_mps: 0.03}
      on: {succeeded: succeeded, failed: failed, preempted: abort}

    recover:
      description: "a failure: withdraw the plug along the socket axis"
      skill: retract
      params: {distance_m: 0.08, speed_mps: 0.03}
      on: {succeeded: failed, failed: failed, preempted: abort}

    abort:
      description: "Ctrl-C: withdraw the plug, then stop"
      skill: retract
      params: {distance_m: 0.08, speed_mps: 0.03}
      on: {succeeded: preempted, failed: failed}
