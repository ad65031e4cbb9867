"""Expert data: parallel, resumable collection to shards, and the sequence dataset.
May import benchmark.sim and benchmark.sensors; never models, train or evaluate."""
