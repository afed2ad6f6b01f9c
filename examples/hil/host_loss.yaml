# The two requirements of docs/hil.md's first example: after a command the
# left knee reaches its target within 1 s, and when the host dies every
# joint is safe within 21 ms: its 20 ms command watchdog, counted from the
# last command it received, plus the 1 ms control tick in which it sees the
# timeout; the joint sends JOINT_STATE in that tick (change of state). 20 ms
# on the bus would need a watchdog of 19 ms or less.
suite: host loss
up:
  fixed_base: true      # on a stand: nothing falls when the joints go limp
  initial_pose: zero
cases:
  - name: the left knee reaches its target within 1 s
    always:
      - signal: JOINT_STATE[left_knee].FAULT_CODE
        "==": 0
    steps:
      - console: wait operational 2
      - console: joint left_knee pos 0.5
      - wait_for: JOINT_STATE[left_knee].POSITION
        in: [0.49, 0.51]
        within: 1.0
      - hold: JOINT_STATE[left_knee].POSITION
        in: [0.49, 0.51]
        for: 0.2
  - name: when the host dies every joint is safe within 21 ms
    steps:
      - console: wait operational 2
      - fault: {kill: host}
      - wait_for: JOINT_STATE[*].STATE
        "==": SAFE
        within: 0.021
      - hold: JOINT_STATE[*].STATE
        "==": SAFE
        for: 0.2
