# LBC on the paper profile: the published sizes (LbcConfig's defaults, benchmark/models/baselines/lbc.py), with
# on-policy rounds after the offline student (DAgger: the student drives, the expert labels).
# Three rounds of 290 episodes (a tenth of the expert data each) and 5,000 steps: our choice.
on_policy: {rounds: 3, episodes: 290, steps: 5000, batch: 10}
