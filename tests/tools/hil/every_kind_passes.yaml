# Every step kind, each passing (tests/tools/hil_run_test.py).
suite: every kind passes
up: {fixed_base: true, initial_pose: zero, timeout: 10}
cases:
  - name: console, wait_for, hold, expect_sim and record
    always:
      - signal: JOINT_STATE[left_knee].FAULT_CODE
        "==": 0
      - sim: pelvis_z_m
        ">": 0.5
    steps:
      - console: wait operational 2
      - console: joint left_knee pos 0.5
        output: "joint left_knee: moving to 0.5000 rad"
      - wait_for: JOINT_STATE[left_knee].POSITION
        in: [0.48, 0.52]
        within: 1.0
      - hold: JOINT_STATE[left_knee].POSITION
        in: [0.48, 0.52]
        for: 0.1
      - expect_sim: joint_rad:left_knee
        in: [0.48, 0.52]
      - record: start
        file: part.log
      - wait: 0.05
      - record: stop
  - name: send, check_period and expect_absent
    always:
      - absent: EMCY[*]
    steps:
      - console: wait operational 2
      - check_period: JOINT_STATE[left_knee]
        period: 0.002
        tolerance: 0.0002
        frames: 20
      - expect_absent: ESTOP
        for: 0.1
      - send: PARAM_REQ[left_knee]
        signals: {COMMAND: READ, INDEX: 2}
      - wait_for: PARAM_RSP[left_knee].VALUE
        "==": 18          # the watchdog timeout, ms
        within: 0.05
  - name: every fault
    steps:
      - console: wait operational 2
      - fault: {bus: leg_l, node: host, set: "drop=1.0"}
      - wait_for: JOINT_STATE[left_knee].STATE
        "==": SAFE
        within: 0.1
      - fault: {bus: leg_l, node: host, set: clear}
      - fault: {push: pelvis, force: [100, 0, 0], duration: 0.1}
      - fault: {sensor: imu, kind: stuck, duration: 0.2}
      - fault: {power_cycle: left_elbow, off: 0.05}
      - wait_for: HEARTBEAT[left_elbow].STATE
        "==": BOOT
        within: 0.2
      - flash: left_wrist
        version: 1.3.0
      - wait_for: FW_INFO[left_wrist].VERSION_MINOR
        "==": 3
        within: 2
      - fault: {kill: host}
      - wait_for: JOINT_STATE[right_knee].STATE
        "==": SAFE
        within: 0.05
