# A campaign's scenario (campaign.yaml): ${joint} and ${limit} are its
# parameters.
suite: joint fault
up: {fixed_base: true, initial_pose: zero}
cases:
  - name: a killed joint e-stops the robot
    steps:
      - console: wait operational 2
      - fault: {kill: ${joint}}
      - wait_for: leg_r:ESTOP.ACTIVE
        "==": 1
        within: ${limit}
