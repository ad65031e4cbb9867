# A SLURM cluster through submitit: one job array per stage. Edit for your cluster (README, "SLURM").
name: slurm
partition: null        # null: the cluster's default partition
timeout_min: 240       # per job; training that runs over is requeued and resumes from its checkpoint
gpus_per_job: 0        # 1 for the paper profile on GPUs
cpus_per_job: 2
mem_gb: 16
array_parallelism: 64  # most array tasks running at once (also capped by --max-parallel)
max_requeues: 3
