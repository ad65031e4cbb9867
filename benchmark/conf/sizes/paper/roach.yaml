# Roach on the paper profile: the published sizes (RoachConfig's defaults, benchmark/models/baselines/roach.py), with
# on-policy rounds after the offline student (DAgger: the student drives, the expert labels).
# Three rounds of 290 episodes (a tenth of the expert data each) and 5,000 steps: our choice.
on_policy: {rounds: 3, episodes: 290, steps: 5000, batch: 10}
# The coach then fine-tuned by PPO in the simulator before its student (Roach's PPO settings,
# 12,288 transitions per iteration): 25 iterations, about 307,000 transitions, our choice (Roach's
# coach learns from PPO alone over millions of steps).
ppo: {iterations: 25}
