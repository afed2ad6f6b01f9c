# The two requirements of docs/hil.md's first example: after a command the
# left knee reaches its target within 1 s, and when the host dies every
# joint is safe within 20 ms: its 18 ms command watchdog, counted from the
# last command it received (at most 2 ms before the host's death, the
# command period), plus the 1 ms tick in which the command was read; the
# joint sends JOINT_STATE in the tick it goes safe (change of state).
# The knee's target is the stand pose's 0.5 rad, reached within 0.03 rad: on
# the stand every leg joint moves at once and the legs' PD in the air rings
# the knee by up to 0.02 rad for a while.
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
      - console: pose stand
      - wait_for: JOINT_STATE[left_knee].POSITION
        in: [0.47, 0.53]
        within: 1.0
      - hold: JOINT_STATE[left_knee].POSITION
        in: [0.47, 0.53]
        for: 0.2
  - name: when the host dies every joint is safe within 20 ms
    steps:
      - console: wait operational 2
      - fault: {kill: host}
      - wait_for: JOINT_STATE[*].STATE
        "==": SAFE
        within: 0.020
      - hold: JOINT_STATE[*].STATE
        "==": SAFE
        for: 0.2
