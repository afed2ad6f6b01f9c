# The command watchdog latches: a joint that missed its commands for 50 ms
# stays safe when they come back, until an explicit reset.
suite: watchdog latch
up: {fixed_base: true, initial_pose: zero, operator: true}  # reset is privileged: the rig's operator logs in at start
cases:
  - name: the watchdog's safe state latches until reset
    steps:
      - console: wait operational 2
      - fault: {bus: leg_l, node: host, set: "drop=1.0"}
      - wait_for: JOINT_STATE[left_knee].STATE
        "==": SAFE
        within: 0.025
      - wait: 0.025
      - fault: {bus: leg_l, node: host, set: clear}
      - hold: JOINT_STATE[left_knee].STATE
        "==": SAFE
        for: 0.2
      - console: reset
      - wait_for: JOINT_STATE[left_knee].STATE
        "==": OPERATIONAL
        within: 1.0
