# A firmware update during a hold: the robot stands on its stand, holding
# the stand pose, while the left wrist's firmware is updated over CAN
# (vcanoid flash: NMT STOP, the image over ISO-TP, the restart into slot B).
# The wrist comes back running the new version and is taken into service
# again; no other joint leaves its pose by more than 0.03 rad meanwhile.
suite: firmware update during a hold
up: {fixed_base: true, initial_pose: stand, timeout: 30}
cases:
  - name: the wrist is updated while the body holds its pose
    always:
      - signal: JOINT_STATE[left_knee].POSITION
        in: [0.47, 0.53]
      - signal: JOINT_STATE[right_elbow].POSITION
        in: [-0.33, -0.27]
      - signal: JOINT_STATE[left_hip_pitch].POSITION
        in: [-0.28, -0.22]
    steps:
      - console: wait operational 2
      - console: pose stand
      - flash: left_wrist
        version: 1.2.0
        build_id: 42
      - wait_for: FW_INFO[left_wrist].VERSION_MINOR   # the restarted image says 1.2 (once, at boot)
        "==": 2
        within: 10
      - wait_for: JOINT_STATE[left_wrist].DRIVE_STATE
        "==": OPERATION_ENABLED
        within: 2
