# A regression scenario made from a recorded trace: the left knee's answer
# to `joint left_knee pos 0.5`, as recorded once and now held to. The
# figures come from the recording of host_loss.yaml's first case:
#
#   vcanoid hil run examples/hil/host_loss.yaml --keep-recordings --out rec
#   vcanoid trace decode rec/host-loss/the-left-knee-reaches-its-target-within-1-s/recording.log \
#       --dbc dbc/vcanoid.dbc --json --time virtual | grep '"JOINT_STATE","node":4' | grep leg_l
#
# The command went out at t=0.018 s; JOINT_STATE[left_knee].POSITION was
# first >= 0.25 rad at 0.286 s and >= 0.49 rad at 0.492 s, never above
# 0.4976 rad (no overshoot), and settled at 0.4918 rad (the knee sags under
# its shank's weight on the stand). Each time below is the recorded one with
# 10-15 ms either side: a slower or faster ramp, an overshoot or a different
# resting point fails the case. Re-recorded for the safety supervisor's
# jerk- and acceleration-limited stream (docs/safety.md: 10 rad/s^2, 200
# rad/s^3, 1.5 rad/s); the 1.5 rad/s ramp without them reached the same
# points at 0.186 s and 0.352 s.
suite: regression knee step (recorded)
up: {fixed_base: true, initial_pose: zero}
cases:
  - name: the knee's step response is the recorded one
    always:
      - signal: JOINT_STATE[left_knee].POSITION
        "<=": 0.505
    steps:
      - console: wait operational 2
      - console: joint left_knee pos 0.5
      - hold: JOINT_STATE[left_knee].POSITION        # not at half way before 0.274 s
        "<": 0.25
        for: 0.255
      - wait_for: JOINT_STATE[left_knee].POSITION    # but by 0.299 s
        ">=": 0.25
        within: 0.025
      - hold: JOINT_STATE[left_knee].POSITION        # not at 0.49 before 0.480 s
        "<": 0.49
        for: 0.194
      - wait_for: JOINT_STATE[left_knee].POSITION    # but by 0.505 s
        ">=": 0.49
        within: 0.025
      - wait: 0.15
      - hold: JOINT_STATE[left_knee].POSITION        # resting where it rested
        in: [0.486, 0.496]
        for: 0.05
