suite: every step kind
up: {fixed_base: true, initial_pose: zero, timeout: 10}
cases:
  - name: periods absence and recording
    always:
      - absent: EMCY[*]
      - sim: pelvis_z_m
        ">": 0.5
    steps:
      - console: wait operational 2
      - check_period: JOINT_STATE[left_knee]
        period: 0.002
        tolerance: 0.0002
        frames: 20
      - expect_absent: ESTOP
        for: 0.1
      - record: start
        file: part.log
      - wait: 0.05
      - record: stop
  - name: send a parameter write
    steps:
      - console: wait operational 2
      - send: PARAM_REQ[left_knee]
        signals: {COMMAND: WRITE, INDEX: 2, VALUE: 100}
      - wait_for: PARAM_RSP[left_knee].ABORT
        "==": OK
        within: 0.05
  - name: faults are injected
    steps:
      - console: wait operational 2
      - fault: {bus: leg_l, node: host, set: "drop=1.0"}
      - wait_for: JOINT_STATE[left_knee].STATE
        "==": SAFE
        within: 0.1
      - fault: {bus: leg_l, node: host, set: "drop=0"}
      - fault: {push: pelvis, force: [100, 0, 0], duration: 0.1}
      - fault: {sensor: imu, kind: stuck, duration: 0.2}
      - fault: {power_cycle: left_elbow, off: 0.05}
      - wait_for: HEARTBEAT[left_elbow].STATE
        "==": BOOT
        within: 0.2
