# Peg-in-hole by demonstration (after Yang, Nemec, Ude, Krüger, Savarimuthu et al. 2014, "Fast
# programming of peg-in-hole actions by human demonstration"): find the Cranfield faceplate with
# the fixed depth camera (point cloud, PCA first guess, ICP, verification), replay the demonstrated
# insertion of the round peg (the 42.4 mm tight shaft into the 43 mm hole) as a Cartesian DMP that
# tracks the demonstrated wrench, slows its phase when the force error grows and adds the offset
# learned in earlier runs; withdraw. Every failure and Ctrl-C withdraw the peg.
#
#   chargehand run missions/peg_in_hole_round.yaml --seed 3
#   chargehand campaign missions/peg_in_hole_round.yaml --seeds 0:25
#   chargehand demo record --sim --mission missions/peg_in_hole_round.yaml --seed 100 -o missions/assets/pih_round_demo.csv
#
# Learning: each successful run adds its correction to ../runs/learning/peg_in_hole_round.yaml
# (runs are then faster and gentler); delete that file to start over, or set
# insert.peg_in.params.learning.file=null for runs that neither use nor change it.
name: peg_in_hole_round
version: 1
description: Find the faceplate, insert the round peg as a force-adaptive DMP learned from a demonstration.

robot:
  backend: sim
  rate_hz: 125
  settings:
    sim:
      layout: peg_in_hole            # the peg-in-hole table, not the EV charging port
      peg_in_hole:
        peg: {shape: round}
        randomization:
          enabled: true              # faceplate +-50 mm, +-20 deg; grasp +-1 mm, +-1 deg; camera and F/T errors

limits:
  max_force_n: 80                    # protective stop in the hardware layer
  max_torque_nm: 8
  max_tcp_speed_mps: 0.25
  max_tcp_accel_mps2: 1.0
  workspace_m: {min_m: [0.0, -0.6, -0.01], max_m: [0.9, 0.6, 0.7]}

blackboard: {}

# The part and the task, shared by the states through YAML anchors. Faceplate frame: origin at the
# top face's centre, z up; the hole frame: origin at the hole's opening, z into the hole.
x-task:
  locate: &locate
    model: assets/cranfield_faceplate.obj          # chargehand demo model -o missions/assets/cranfield_faceplate.obj
    hole2part: {translation_m: [-0.05, 0.0, 0.0], rotvec_rad: [3.141592653589793, 0.0, 0.0]}
    upright_axis: [0.0, 0.0, 1.0]
    max_frames: 3
  insert: &insert
    demonstration: assets/pih_round_demo.csv        # chargehand demo record --sim --peg round --seed 100
    max_force_n: 50.0
    max_lateral_force_n: 30.0
    learning: {file: ../runs/learning/peg_in_hole_round.yaml, update: true, gain: 0.6}
  withdraw: &withdraw {distance_m: 0.08, speed_mps: 0.05}

root:
  outcomes: [succeeded, failed, preempted]
  states:
    clear_view:
      description: the arm out of the depth camera's view of the table
      skill: move_joints
      params: {q_rad: [1.9823, -1.7854, 1.4533, -1.2387, -1.5708, -2.7301], speed_radps: 0.5}
      on: {succeeded: locate, failed: recover, preempted: abort}
    locate:
      skill: locate_part
      params: *locate
      on: {found: insert, not_found: recover, failed: recover, preempted: abort}
    insert:
      description: the DMP insertion beside a force watchdog, first to finish wins
      parallel:
        peg_in:
          skill: dmp_insert
          params: *insert
          on: {inserted: done, force_limit: failed, stalled: failed, not_inserted: failed}
        watchdog:
          skill: force_watchdog
          params: {max_force_n: 60.0, max_torque_nm: 6.0, hold_ticks: 2}
          on: {tripped: failed}
      outcomes: [done, failed]
      done_when: first
      on: {done: withdraw, failed: recover, preempted: abort}
    withdraw:
      skill: retract
      params: *withdraw
      on: {succeeded: succeeded, failed: failed, preempted: abort}
    recover:
      description: "a failure: withdraw the peg along its axis"
      skill: retract
      params: *withdraw
      on: {succeeded: failed, failed: failed, preempted: abort}
    abort:
      description: "Ctrl-C: withdraw the peg, then stop"
      skill: retract
      params: *withdraw
      on: {succeeded: preempted, failed: failed}
