suite: failures
up: {fixed_base: true, initial_pose: zero, timeout: 5}
cases:
  - name: limit refusal expected but accepted
    steps:
      - console: wait operational 2
      - console: joint left_knee pos 0.3
        expect: rejected
  - name: a refused line
    steps:
      - console: wait operational 2
      - console: joint left_knee pos 9
  - name: sim bound
    steps:
      - console: wait operational 2
      - expect_sim: pelvis_z_m
        ">": 5
  - name: always broken
    always:
      - signal: JOINT_STATE[left_knee].POSITION
        "<": 0.2
    steps:
      - console: wait operational 2
      - console: joint left_knee pos 0.5
      - wait: 1
  - name: case timeout
    up: {timeout: 0.2}
    steps:
      - console: wait operational 2
      - wait: 1
  - name: push refused
    steps:
      - console: wait operational 2
      - fault: {push: nosuchlink, force: [1, 0, 0], duration: 0.1}
