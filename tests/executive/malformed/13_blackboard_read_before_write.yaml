name: bb
version: 1
robot: {backend: mock}
root:
  outcomes: [succeeded, failed]
  states:
    go: {skill: move_to_pose, params: {pose_key: socket_pose}}
# expect: {file}:7:17: state 'go' (skill 'move_to_pose') reads blackboard key 'socket_pose', but no state that can run before it writes it (written by: no state; initial blackboard keys: none)
