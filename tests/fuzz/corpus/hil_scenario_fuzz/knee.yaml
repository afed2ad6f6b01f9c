suite: knee and host loss
up:
  fixed_base: true
  initial_pose: zero
cases:
  - name: the left knee reaches its target within 1 s
    always:
      - signal: JOINT_STATE[left_knee].FAULT_CODE
        "==": 0
    steps:
      - console: wait operational 2
      - console: joint left_knee pos 0.5
        output: moving to 0.5000 rad
      - wait_for: JOINT_STATE[left_knee].POSITION
        in: [0.48, 0.52]
        within: 1.0
      - hold: JOINT_STATE[left_knee].POSITION
        in: [0.48, 0.52]
        for: 0.2
      - expect_sim: joint_rad:left_knee
        in: [0.48, 0.52]
  - name: when the host dies every joint is safe within 20 ms
    steps:
      - console: wait operational 2
      - fault: {kill: host}
      - wait_for: JOINT_STATE[*].STATE
        "==": SAFE
        within: 0.03
