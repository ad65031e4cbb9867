# submitit local jobs on this machine; --max-parallel caps how many run at once (default: cores).
name: local
timeout_min: 720
