# A node forced bus-off (with manual recovery, so it stays there) neither
# sends nor receives: the host loses the left knee's heartbeat and e-stops
# the robot; the knee, hearing no commands, goes safe by its own watchdog.
suite: bus off
up: {fixed_base: true, initial_pose: zero}
cases:
  - name: a joint that goes bus-off e-stops the robot
    steps:
      - console: wait operational 2
      - fault: {bus: leg_l, node: left_knee, set: "recovery=manual bus_off"}
      - wait: 0.002     # a frame already on the wire ends first
      - expect_absent: JOINT_STATE[left_knee]
        for: 0.05
      - wait_for: arm_l:ESTOP.ACTIVE
        "==": 1
        within: 0.2
      - console: status
        output: "E-STOP: heartbeat lost from left_knee"
