# A joint process that dies (its controller loses power for good) goes
# silent: the host misses its heartbeat for 3 periods (150 ms) and stops the
# robot with an e-stop on every bus, every 10 ms, until `reset`.
suite: joint loss
up: {fixed_base: true, initial_pose: zero}
cases:
  - name: a silent joint e-stops the robot within 200 ms
    steps:
      - console: wait operational 2
      - fault: {kill: left_knee}
      - expect_absent: ESTOP
        for: 0.1
      - wait_for: leg_r:ESTOP.ACTIVE
        "==": 1
        within: 0.1
      - check_period: arm_r:ESTOP
        period: 0.01
        tolerance: 0.0015   # the frames on vcan are stamped with the tick they are read in
        frames: 5
      - console: status
        output: "E-STOP: heartbeat lost from left_knee"
      - console: joint right_knee pos 0.3
        expect: rejected
