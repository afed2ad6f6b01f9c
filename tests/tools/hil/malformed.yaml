suite: malformed
cases:
  - name: a typo in a step
    steps:
      - console: wait operational 2
      - wait_for: JOINT_STATE[left_knee].POSITION
        in: [0.4, 0.6]
        witihn: 1.0
