# 2 joints x 2 limits x 2 seeds = 8 runs in 4 shards (tests/tools/hil_campaign_test.sh).
# The 0.1 s limit is shorter than the 150 ms heartbeat timeout: those cells fail.
campaign: joint faults
scenarios: [joint_fault.yaml]
parameters:
  joint: [left_knee, right_elbow]
  limit: [0.25, 0.1]
seeds: [1, 2]
shards: 4
