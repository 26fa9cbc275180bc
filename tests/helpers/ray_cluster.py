"""A multi-node Ray cluster on this machine for tests, and shard functions that pace or stall.

`local_cluster` starts a head that runs no tasks and worker nodes of one CPU each, every node
its own raylet process (`ray.cluster_utils.Cluster`), under a private temporary folder: Ray's
"latest cluster" file is written there, so a `ray.init()` elsewhere on the machine never finds
this cluster, and teardown stops this cluster's nodes one by one (never `ray stop`).

The shard functions wrap `tests.pipelines.fake_dataset.build_shard` (same bytes) and read
control files in the task's `control_dir`, so that they behave the same on every node:

- `pace`: seconds each shard sleeps first (so that shards spread over the nodes);
- `stall-<shard>`: that shard's first run writes its first table file, half of the second one's
  bytes to the temporary name the atomic writer uses, then `stalled-<shard>` (JSON: the Ray node
  id and pid) and sleeps until its node is killed.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import socket
import tempfile
import time
from pathlib import Path
from typing import Iterator

from contract.atomic import atomic_write_text, temporary_path
from tests.pipelines import fake_dataset

# Lost nodes are noticed within seconds, not Ray's default of about 30 s; still loose enough that a
# busy two-core machine does not lose a live node.
FAST_NODE_FAILURE = {
    "health_check_initial_delay_ms": 0,
    "health_check_period_ms": 1000,
    "health_check_timeout_ms": 2000,
    "health_check_failure_threshold": 4,
    "timeout_ms_task_wait_for_death_info": 2000,
}
STALL_SECONDS = 120


@contextlib.contextmanager
def local_cluster(workers: int = 2, cpus_per_worker: int = 1) -> Iterator:
    """A `ray.cluster_utils.Cluster`: a head with 0 CPUs and `workers` nodes; stopped on exit."""
    import ray
    from ray.cluster_utils import Cluster

    temp = tempfile.mkdtemp(prefix="rayc-", dir="/tmp")  # short: Ray's socket paths must fit 107 bytes
    saved = os.environ.get("RAY_TMPDIR")
    os.environ["RAY_TMPDIR"] = temp
    cluster = None
    try:
        cluster = Cluster(initialize_head=True, enable_token_auth=False, head_node_args={
            "num_cpus": 0, "include_dashboard": False, "_system_config": FAST_NODE_FAILURE})
        for _ in range(workers):
            cluster.add_node(wait=False, num_cpus=cpus_per_worker)  # the raylets start side by side
        cluster.wait_for_nodes()
        yield cluster
    finally:
        if ray.is_initialized():
            ray.shutdown()
        if cluster is not None:
            cluster.shutdown()
        if saved is None:
            os.environ.pop("RAY_TMPDIR", None)
        else:
            os.environ["RAY_TMPDIR"] = saved
        shutil.rmtree(temp, ignore_errors=True)


def top_up(cluster, workers: int = 2, cpus_per_worker: int = 1) -> None:
    """Add worker nodes until the cluster has `workers` (after a test removed some)."""
    while len(cluster.worker_nodes) < workers:
        cluster.add_node(wait=False, num_cpus=cpus_per_worker)
    cluster.wait_for_nodes()


def wait_for_file(path: Path, timeout: float) -> Path:
    """`path` once it exists; TimeoutError after `timeout` seconds."""
    deadline = time.monotonic() + timeout
    while not path.exists():
        if time.monotonic() > deadline:
            raise TimeoutError(f"{path} did not appear within {timeout} s")
        time.sleep(0.05)
    return path


def _node_id() -> str:
    import ray

    return ray.get_runtime_context().get_node_id() if ray.is_initialized() else socket.gethostname()


def _stall_on_second_table_file(task) -> None:
    """Make this process's next table writes: the first in full, the second half-way, then hang."""
    import contract.parquet as parquet

    original = parquet.atomic_write_bytes
    written: list[Path] = []

    def write(path: Path, data: bytes) -> Path:
        if not written:
            written.append(path)
            return original(path, data)
        parquet.atomic_write_bytes = original
        tmp = temporary_path(path)
        tmp.parent.mkdir(parents=True, exist_ok=True)
        tmp.write_bytes(data[: len(data) // 2])
        signal = Path(task.config.control_dir) / f"stalled-{task.name}"
        atomic_write_text(signal, json.dumps({"node_id": _node_id(), "pid": os.getpid(), "first": str(written[0]),
                                              "half": str(tmp)}))
        time.sleep(STALL_SECONDS)
        raise RuntimeError(f"{task.name}: stalled {STALL_SECONDS} s and its node was never killed")

    parquet.atomic_write_bytes = write


def paced_shard(task) -> dict:
    """`fake_dataset.build_shard`, paced or stalled by the control files (module docstring)."""
    control = Path(task.config.control_dir)
    pace = control / "pace"
    if pace.exists():
        time.sleep(float(pace.read_text()))
    output = fake_dataset.build_shard(task)
    stall = control / f"stall-{task.name}"
    try:
        stall.unlink()  # the first run only
    except FileNotFoundError:
        return output
    _stall_on_second_table_file(task)
    return output
