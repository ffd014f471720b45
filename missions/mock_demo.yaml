# A dry run on the kinematic mock robot: no physics, a virtual wall stands in for a surface.
# Run it: chargehand run missions/mock_demo.yaml
name: mock_demo
version: 1
description: Approach a virtual wall, touch it under a force watchdog, back off, hold.
robot:
  backend: mock
  rate_hz: 125
  settings:
    mock:
      force_noise_n: 0.1
      wall: {point_m: [0.55, 0.0, 0.0], normal: [-1.0, 0.0, 0.0], stiffness_npm: 20000}
limits:
  max_force_n: 60
  max_tcp_speed_mps: 0.25
  workspace_m: {min_m: [-0.8, -0.8, 0.0], max_m: [0.8, 0.8, 0.9]}
root:
  outcomes: [succeeded, failed, preempted]
  states:
    approach:
      skill: move_to_pose
      params: {position_m: [0.50, 0.15, 0.50], speed_mps: 0.1}
      timeout_s: 5
      on: {succeeded: touch, failed: back_off}
    touch:
      parallel:
        motion:
          skill: move_relative
          params: {offset_m: [0.0, 0.0, 0.08], speed_mps: 0.02, stop_on_force_n: 8}
          on: {contact: touched, succeeded: no_contact, failed: failed}
        watchdog:
          skill: force_watchdog
          params: {max_force_n: 40}
          on: {tripped: failed, failed: failed}
      outcomes: [touched, no_contact, failed]
      done_when: first
      timeout_s: 10
      on: {touched: back_off, no_contact: back_off, failed: back_off, preempted: back_off}
    back_off:
      skill: move_relative
      params: {offset_m: [0.0, 0.0, -0.05], speed_mps: 0.05}
      retry: {max_attempts: 2, delay_s: 0.2}
      on: {succeeded: hold, contact: failed}
    hold:
      skill: hold
      params: {duration_s: 0.5, max_force_n: 20}
      on: {succeeded: succeeded, force_limit: failed}
