"""Models: image encoder, lift-splat, RSSM, decoders, policy, MILE (mile.py) and baselines/.
Imports torch and the sensors' geometry; never benchmark.train, evaluate or later stages."""
