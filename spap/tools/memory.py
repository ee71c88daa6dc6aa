"""Peak memory of a sweep: the driver's and its worker processes', each sweep in a fresh process.

    python -m spap.tools.memory EPISODES RUN_DIR [planner=idm1 ...]   -> one JSON line on stdout

The bench runs this at two sweep sizes to show the driver's memory stays flat as a sweep grows
(chunks go to disk as they finish; only the final table is held, a few hundred bytes an episode).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

KIB_PER_MIB = 1024


def peak_rss_mib(pid: int | str = "self") -> float:
    """[MiB] the peak resident set (VmHWM) of a live process."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / KIB_PER_MIB
    return float("nan")


def child_pids() -> list[int]:
    """This process's direct children (the loky workers among them)."""
    children = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == os.getpid():
                children.append(int(entry.name))
    return children


def measure(episodes: int, run_dir: Path, overrides: list[str]) -> dict[str, Any]:
    """A sweep of ``episodes`` in a fresh process; its driver's and workers' peak memory [MiB]."""
    out = subprocess.run(
        [sys.executable, "-m", "spap.tools.memory", str(episodes), str(run_dir), *overrides],
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    from hydra import compose, initialize_config_dir

    from spap.config.paths import CONF_DIR
    from spap.config.store import register_configs
    from spap.sweep.pipeline import run

    episodes, run_dir, overrides = int(sys.argv[1]), Path(sys.argv[2]), sys.argv[3:]
    register_configs()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose(
            "sweep", overrides=["progress=false", "record=none", *overrides, f"episodes={episodes}"]
        )
    run(cfg, run_dir)
    workers = [peak_rss_mib(pid) for pid in child_pids()]
    print(
        json.dumps(
            {
                "episodes": episodes,
                "driver_peak_mib": peak_rss_mib(),
                "worker_peak_mib": max(workers) if workers else float("nan"),
                "workers": len(workers),
            }
        )
    )


if __name__ == "__main__":
    main()
