"""The SLURM side of the runner, fast: comparing two results folders (what `nox -s slurm` checks
the SLURM launcher with), the launcher's config and sbatch parameters, and, where `sinfo` answers
(a real cluster), that squeue sees a cancelled job end. The full run on a cluster is .ci/slurm.sh."""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from pathlib import Path

import pytest

from benchmark.files import write_json
from benchmark.specs.compare import load_records, main
from benchmark.specs.launchers import SlurmQueue, load_launcher, slurm_parameters


def record(unit: str, metrics: dict, status: str = "done", spec: str = "tiny") -> dict:
    return {"unit": unit, "stage": unit.split("-")[0], "name": unit, "hash": unit.split("-")[1], "spec": spec,
            "profile": "ci", "status": status, "metrics": metrics}


def folder(root: Path, *records: dict) -> Path:
    for r in records:
        write_json(root / r["spec"] / "ci" / f"{r['unit']}.json", r)
    write_json(root / "tiny" / "ci" / "summary.json", {"not": "a record"})  # other JSON is skipped
    return root


EVAL = {"driving_score": 31.5, "route_completion": 40.0, "inference_hz": 41.2, "val": float("nan")}


def test_identical_folders_compare_equal_but_for_timing(tmp_path, capsys):
    a = folder(tmp_path / "a", record("train-aaa", {"final_loss": 0.5}), record("evaluate-bbb", EVAL))
    b = folder(tmp_path / "b", record("train-aaa", {"final_loss": 0.5}),
               record("evaluate-bbb", {**EVAL, "inference_hz": 3.4}))  # a wall-clock rate differs
    assert len(load_records(a)) == 2
    assert main([str(a), str(b)]) == 0
    assert "identical" in capsys.readouterr().out
    assert main([str(a / "tiny" / "ci"), str(b)]) == 0  # a spec/profile folder or one above it
    assert main([str(a), str(b), "--ignore", ""]) == 1  # everything compared: the rate differs


def test_a_changed_metric_a_missing_unit_and_a_failed_unit_are_differences(tmp_path, capsys):
    a = folder(tmp_path / "a", record("train-aaa", {"final_loss": 0.5}), record("evaluate-bbb", EVAL),
               record("evaluate-ccc", EVAL))
    b = folder(tmp_path / "b", record("train-aaa", {"final_loss": 0.5000001}), record("evaluate-bbb", EVAL),
               record("evaluate-ddd", EVAL, status="interrupted"))
    assert main([str(a), str(b)]) == 1
    out = capsys.readouterr().out
    assert "final_loss 0.5 != 0.5000001" in out
    assert "evaluate-ccc (evaluate-ccc): only in A" in out and "evaluate-ddd (evaluate-ddd): only in B" in out
    assert "3 difference(s)" in out


def test_subset_compares_only_the_units_of_a(tmp_path, capsys):
    a = folder(tmp_path / "a", record("train-aaa", {"final_loss": 0.5}))
    b = folder(tmp_path / "b", record("train-aaa", {"final_loss": 0.5}), record("evaluate-bbb", EVAL))
    assert main([str(a), str(b)]) == 1
    assert main([str(a), str(b), "--subset"]) == 0
    b2 = folder(tmp_path / "b2", record("train-aaa", {"final_loss": 0.5}, status="interrupted"))
    assert main([str(a), str(b2), "--subset"]) == 1
    assert "status done in A, interrupted in B" in capsys.readouterr().out


def test_a_folder_without_records_is_an_error(tmp_path):
    a = folder(tmp_path / "a", record("train-aaa", {"final_loss": 0.5}))
    (tmp_path / "empty").mkdir()
    assert main([str(a), str(tmp_path / "empty")]) == 2


def test_slurm_keys_come_from_the_environment(monkeypatch):
    cfg = load_launcher("slurm")
    params = slurm_parameters(cfg, "train", "tiny", max_parallel=8)
    assert params["name"] == "mile-bench-tiny-train" and params["cpus_per_task"] == cfg.cpus_per_job
    assert "gpus_per_node" not in params and "slurm_partition" not in params  # unset: left to the cluster
    monkeypatch.setenv("MILE_BENCH_SLURM_PARTITION", "gpu,cpu")
    monkeypatch.setenv("MILE_BENCH_SLURM_GPUS", "1")
    monkeypatch.setenv("MILE_BENCH_SLURM_MEM_GB", "5")
    monkeypatch.setenv("MILE_BENCH_SLURM_ARRAY_PARALLELISM", "100")
    params = slurm_parameters(load_launcher("slurm"), "evaluate", "tiny", max_parallel=8)
    assert params["slurm_partition"] == "gpu,cpu" and params["gpus_per_node"] == 1 and params["mem_gb"] == 5
    assert params["slurm_array_parallelism"] == 8  # capped by --max-parallel


def test_squeue_states_a_job_that_ended_and_one_gone_from_the_queue(tmp_path, monkeypatch):
    """The launcher's view of a stage's jobs, from a stand-in squeue: a job still queued or
    requeued is not ended; one listed as ended, or not listed at all, is; a failing squeue
    keeps the last answer rather than ending every job."""
    squeue = tmp_path / "squeue"
    squeue.write_text('#!/bin/sh\n[ -e "$0.fail" ] && exit 1\nprintf "7_0|COMPLETED\\n7_1|PENDING\\n8|PREEMPTED\\n"\n')
    squeue.chmod(0o755)
    monkeypatch.setenv("PATH", f"{tmp_path}:{os.environ['PATH']}")
    queue = SlurmQueue(every=0.0)
    assert queue.ended("7_0") == "COMPLETED"
    assert queue.ended("7_1") is None and queue.ended("8") is None  # a preempted job may come back
    assert queue.ended("9") == "gone from the queue"
    (tmp_path / "squeue.fail").touch()
    assert queue.ended("7_1") is None and queue.ended("7_0") == "COMPLETED"


def _sinfo_works() -> bool:
    if shutil.which("sinfo") is None:
        return False
    return subprocess.run(["sinfo"], capture_output=True).returncode == 0


@pytest.mark.skipif(not _sinfo_works(), reason="no SLURM cluster answers sinfo (.ci/slurm.sh starts one)")
def test_squeue_sees_a_cancelled_job_end(tmp_path):
    """Without accounting storage sacct says nothing, so submitit alone would wait forever on a
    cancelled job; the launcher's squeue view must see it end."""
    out = subprocess.run(["sbatch", "--parsable", "--job-name=mile-bench-test", "--time=2", "--mem=100M",
                          f"--output={tmp_path}/out", "--wrap", "sleep 60"], capture_output=True, text=True, check=True)
    job = out.stdout.strip().split(";")[0]
    queue = SlurmQueue(every=0.0)
    assert queue.ended(job) is None  # pending or running
    subprocess.run(["scancel", job], check=True)
    deadline = time.monotonic() + 30
    while queue.ended(job) is None and time.monotonic() < deadline:
        time.sleep(0.5)
    assert queue.ended(job) in ("CANCELLED", "gone from the queue")
