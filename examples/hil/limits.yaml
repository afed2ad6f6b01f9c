# Limits are refused twice: the host's safety supervisor refuses a target
# beyond the URDF limit before anything is sent, and the joint clamps a
# command from elsewhere to its soft limit.
suite: limit refusal
up: {fixed_base: true, initial_pose: zero}
cases:
  - name: the host refuses a target beyond the limit
    steps:
      - console: wait operational 2
      - console: joint left_knee pos 9
        expect: rejected
        output: "outside the joint's limits"
      - hold: JOINT_STATE[left_knee].POSITION
        in: [-0.01, 0.01]
        for: 0.2
  - name: the joint clamps a command beyond its soft limit
    always:
      - signal: JOINT_STATE[left_knee].POSITION
        "<=": 2.41
    steps:
      - console: wait operational 2
      - fault: {bus: leg_l, node: host, set: "drop=1.0"}
      - send: leg_l:JOINT_CMD[left_knee]
        signals: {MODE: POSITION, POSITION: 3.0, KP: 700, KD: 8, VELOCITY: 1.5, TORQUE_LIMIT: 200}
        period: 0.002
        for: 2.5
      - wait_for: JOINT_STATE[left_knee].STATUS_LIMIT
        "==": 1
        within: 0.1
      - wait_for: JOINT_STATE[left_knee].POSITION
        ">=": 2.35
        within: 2.0
