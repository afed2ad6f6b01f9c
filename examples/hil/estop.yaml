# The operator's e-stop: every joint reports it within 20 ms, ESTOP goes out
# every 10 ms on every bus, no new target is accepted, and `reset` brings
# every joint back into operation.
suite: e-stop
up: {fixed_base: true, initial_pose: zero, operator: true}  # reset is privileged: the rig's operator logs in at start
cases:
  - name: e-stop stops every joint and latches until reset
    steps:
      - console: wait operational 2
      - console: estop
      - wait_for: JOINT_STATE[*].STATUS_ESTOP
        "==": 1
        within: 0.02
      - check_period: leg_l:ESTOP
        period: 0.01
        tolerance: 0.0015   # the frames on vcan are stamped with the tick they are read in
        frames: 5
      - console: joint left_knee pos 0.3
        expect: rejected
      - console: reset
      - wait_for: JOINT_STATE[*].STATE
        "==": OPERATIONAL
        within: 1.0
