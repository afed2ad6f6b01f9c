# End-to-end protection: a joint takes a JOINT_CMD only with a good CRC and
# a counter that counts on (docs/protocol.md). The host's own commands to
# leg_l are dropped on the bus, and this scenario commands the left knee
# itself: good frames keep it in operation, broken ones do not feed its
# watchdog, so it goes safe.
suite: e2e faults
up: {fixed_base: true, initial_pose: zero}
cases:
  - name: good frames from another sender keep the joint operational
    steps:
      - console: wait operational 2
      - fault: {bus: leg_l, node: host, set: "drop=1.0"}
      - send: leg_l:JOINT_CMD[left_knee]
        signals: {MODE: POSITION, POSITION: 0, KP: 700, KD: 8, VELOCITY: 1.5, TORQUE_LIMIT: 200}
        period: 0.002
        for: 0.3
      - hold: JOINT_STATE[left_knee].STATE
        "==": OPERATIONAL
        for: 0.2
  - name: frames with a wrong CRC do not feed the watchdog
    steps:
      - console: wait operational 2
      - fault: {bus: leg_l, node: host, set: "drop=1.0"}
      - send: leg_l:JOINT_CMD[left_knee]
        signals: {MODE: POSITION, POSITION: 0, KP: 700, KD: 8, VELOCITY: 1.5, TORQUE_LIMIT: 200, E2E_CRC: 0}
        period: 0.002
        for: 0.3
      - wait_for: JOINT_STATE[left_knee].STATE
        "==": SAFE
        within: 0.025
  - name: frames whose counter does not count on do not feed the watchdog
    steps:
      - console: wait operational 2
      - fault: {bus: leg_l, node: host, set: "drop=1.0"}
      - send: leg_l:JOINT_CMD[left_knee]
        signals: {MODE: POSITION, POSITION: 0, KP: 700, KD: 8, VELOCITY: 1.5, TORQUE_LIMIT: 200, E2E_COUNTER: 7}
        period: 0.002
        for: 0.3
      - wait_for: JOINT_STATE[left_knee].STATE
        "==": SAFE
        within: 0.025
