"""Peak memory of build processes: each process's own high-water resident set size.

On Linux the peak is `VmHWM` of `/proc/self/status`: the high-water mark of this process's own
address space, which starts afresh at `exec`, so a spawned worker does not inherit its parent's
peak (`getrusage`'s `ru_maxrss` keeps the larger of the two across `exec`). Elsewhere it falls
back to `ru_maxrss`. `reset_peak` lowers the mark to the current RSS (Linux `clear_refs`), so
that a long-lived parent can measure one stage at a time.
"""

from __future__ import annotations

import os
import resource
import sys
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

MIB = 1 << 20
_STATUS = Path("/proc/self/status")


def _status_kib(field: str) -> int | None:
    """A `kB` field of `/proc/self/status`, or None where there is none."""
    try:
        text = _STATUS.read_text()
    except OSError:
        return None
    for line in text.splitlines():
        if line.startswith(f"{field}:"):
            return int(line.split()[1])
    return None


def peak_rss_bytes() -> int:
    """This process's peak resident set size in bytes (see the module docstring)."""
    kib = _status_kib("VmHWM")
    if kib is not None:
        return kib * 1024
    maxrss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return maxrss if sys.platform == "darwin" else maxrss * 1024  # macOS says bytes, Linux KiB


def rss_bytes() -> int | None:
    """This process's current resident set size in bytes (None where /proc is missing)."""
    kib = _status_kib("VmRSS")
    return None if kib is None else kib * 1024


def reset_peak() -> bool:
    """Lower this process's peak to its current RSS; False where the system cannot."""
    try:
        Path("/proc/self/clear_refs").write_text("5")
    except OSError:
        return False
    return True


def process_peaks(shards: Iterable[Mapping[str, Any]], parent_peak: int) -> dict[str, Any]:
    """The peak RSS of each process of a build, from `run_build`'s `processes` entries (one per
    shard built) and the parent's own peak: per (stage, host, pid) the largest peak seen at the
    end of its shards, largest first, in MiB. A stage's processes are its pool's (or, with one
    worker, the parent itself)."""
    best: dict[tuple[str, str, int], dict[str, Any]] = {}
    for shard in shards:
        key = (str(shard.get("stage", "")), str(shard.get("host", "")), int(shard["pid"]))
        entry = best.setdefault(key, {"stage": key[0], "host": key[1], "pid": key[2], "peak_rss_bytes": 0,
                                      "shards": 0, "seconds": 0.0})
        entry["peak_rss_bytes"] = max(entry["peak_rss_bytes"], int(shard["peak_rss_bytes"]))
        entry["shards"] += 1
        entry["seconds"] += float(shard.get("seconds", 0.0))
    workers = [{**{k: v for k, v in e.items() if k != "peak_rss_bytes"},
                "max_rss_mib": round(e["peak_rss_bytes"] / MIB, 1), "seconds": round(e["seconds"], 1)}
               for e in best.values()]
    workers.sort(key=lambda w: (-w["max_rss_mib"], w["stage"], w["host"], w["pid"]))
    return {"parent": {"pid": os.getpid(), "max_rss_mib": round(parent_peak / MIB, 1)},
            "max_worker_rss_mib": max((w["max_rss_mib"] for w in workers), default=None),
            "workers": workers}
