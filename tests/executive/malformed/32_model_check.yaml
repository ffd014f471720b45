name: modelcheck
version: 1
robot: {backend: mock}
root:
  outcomes: [succeeded, failed]
  states:
    go: {skill: move_to_pose, params: {speed_mps: 0.1}}
# expect: {file}:7:39: state 'go' (skill 'move_to_pose'): params: expected either position_m (with optional rotvec_rad) or pose_key, found neither
