# Every step kind, each failing on the robot (tests/tools/hil_run_test.py
# checks each case's verdict and message).
suite: every kind fails
up: {fixed_base: true, initial_pose: zero, timeout: 5}
cases:
  - name: console refused
    steps:
      - console: wait operational 2
      - console: joint left_knee pos 9
  - name: console accepted where a refusal was expected
    steps:
      - console: wait operational 2
      - console: joint left_knee pos 0.3
        expect: rejected
  - name: send a command the joint refuses
    steps:
      - console: wait operational 2
      - send: PARAM_REQ[left_knee]
        signals: {COMMAND: WRITE, INDEX: 2, VALUE: 99999}
      - wait_for: PARAM_RSP[left_knee].ABORT
        "==": OK
        within: 0.05
  - name: wait_for times out
    steps:
      - console: wait operational 2
      - wait_for: JOINT_STATE[left_knee].POSITION
        ">": 0.4
        within: 0.1
  - name: hold is broken
    steps:
      - console: wait operational 2
      - console: joint left_knee pos 0.5
      - hold: JOINT_STATE[left_knee].POSITION
        in: [-0.01, 0.01]
        for: 0.5
  - name: expect_absent sees the frame
    steps:
      - console: wait operational 2
      - console: estop
      - expect_absent: leg_l:ESTOP
        for: 0.1
  - name: check_period finds another period
    steps:
      - console: wait operational 2
      - check_period: JOINT_STATE[left_knee]
        period: 0.004
        tolerance: 0.0002
        frames: 10
  - name: expect_sim out of bounds
    steps:
      - console: wait operational 2
      - expect_sim: pelvis_z_m
        ">": 5
  - name: fault refused
    steps:
      - console: wait operational 2
      - fault: {push: no_such_link, force: [10, 0, 0], duration: 0.1}
  - name: wait outlasts the case
    up: {timeout: 0.2}
    steps:
      - console: wait operational 2
      - wait: 1
  - name: record stop without start
    steps:
      - console: wait operational 2
      - record: stop
  - name: an always condition breaks
    always:
      - signal: JOINT_STATE[*].STATE
        "!=": SAFE
    steps:
      - console: wait operational 2
      - fault: {kill: host}
      - wait: 0.3
  - name: the run ends before the step is decided
    steps:
      - console: wait operational 2
      - fault: {kill: host}
      - wait_for: JOINT_STATE[left_knee].POSITION
        ">": 1
        within: 5
  - name: flash an image for another node
    steps:
      - console: wait operational 2
      - flash: left_wrist
        version: 1.2.0
        node: 5
      - wait_for: FW_INFO[left_wrist].VERSION_MINOR
        "==": 2
        within: 1
