# A SLURM cluster through submitit: one job array per stage (README, "SLURM"). Each key can be set
# without editing this file (an edit marks every record's git state dirty) through the environment
# variable beside it, e.g. MILE_BENCH_SLURM_PARTITION=gpu (or gpu,cpu); null leaves it to the cluster.
name: slurm
partition: ${oc.env:MILE_BENCH_SLURM_PARTITION,null}  # null: the cluster's default partition
account: ${oc.env:MILE_BENCH_SLURM_ACCOUNT,null}      # sbatch --account, where the cluster wants one
qos: ${oc.env:MILE_BENCH_SLURM_QOS,null}              # sbatch --qos
# minutes per job; training that runs over is requeued and resumes from its checkpoint
timeout_min: ${oc.decode:${oc.env:MILE_BENCH_SLURM_TIMEOUT_MIN,240}}
gpus_per_job: ${oc.decode:${oc.env:MILE_BENCH_SLURM_GPUS,0}}  # 1 for the paper profile on GPUs; 0 asks for none
cpus_per_job: ${oc.decode:${oc.env:MILE_BENCH_SLURM_CPUS,2}}  # the profile's train.threads is what training uses
mem_gb: ${oc.decode:${oc.env:MILE_BENCH_SLURM_MEM_GB,16}}
# most array tasks running at once (also capped by --max-parallel)
array_parallelism: ${oc.decode:${oc.env:MILE_BENCH_SLURM_ARRAY_PARALLELISM,64}}
# time limits a unit may run into (each requeued) before it counts as interrupted; preemptions do not count
max_requeues: ${oc.decode:${oc.env:MILE_BENCH_SLURM_MAX_REQUEUES,3}}
