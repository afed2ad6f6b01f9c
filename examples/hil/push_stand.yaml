# A push during a stand: the standing robot (free base, on the floor) takes
# a shove on the pelvis and stays up.
suite: push during a stand
up: {initial_pose: stand, timeout: 20}
cases:
  - name: a 100 N push for 0.1 s does not topple the standing robot
    always:
      - sim: tilt_rad
        "<": 0.35
      - sim: pelvis_z_m
        ">": 0.6
    steps:
      - console: wait operational 2
      - console: pose stand
      - wait: 0.5
      - fault: {push: pelvis, force: [100, 0, 0], duration: 0.1}
      - wait: 1.0
      - expect_sim: tilt_rad
        "<": 0.2
      - expect_sim: contact_z_N
        ">": 100
