# The world: simulation rates, the simulated radius around the ego, traffic and jaywalking. Profile paper.
sim_hz: 10
policy_hz: 5
radius: 80.0
traffic_scale: 1.0
jaywalk_probability: 0.3
spawn_gap: 12.0
