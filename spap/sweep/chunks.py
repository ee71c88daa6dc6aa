"""Results written chunk by chunk as episodes finish, so an interrupted sweep can resume.

Each finished chunk goes to ``DIR/chunks/episodes_<first>_<last>.parquet`` atomically
(temp name, then rename): a killed run leaves only complete chunks. ``DIR/chunks/config.json``
holds what defines the episodes' results; resuming with anything else there is refused.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pandas as pd

from spap.config.diff import differences
from spap.errors import UserError
from spap.sweep.outputs import atomic_write_parquet, atomic_write_text

# Keys that do not change any episode's result: they may differ on resume.
RESUME_FREE_KEYS = ("n_jobs", "progress", "record", "record_cap", "resume")
BACKEND_RESUME_FREE_KEYS = ("chunk_episodes", "connect_timeout_s")


def results_defining(config: dict[str, Any]) -> dict[str, Any]:
    """The part of a resolved config that determines the episodes' results."""
    out = {k: v for k, v in config.items() if k not in RESUME_FREE_KEYS}
    out["backend"] = {k: v for k, v in out.get("backend", {}).items() if k not in BACKEND_RESUME_FREE_KEYS}
    return out


class ChunkStore:
    """The chunk files of one run directory."""

    def __init__(self, run_dir: Path) -> None:
        self.directory = Path(run_dir) / "chunks"

    def files(self) -> list[Path]:
        return sorted(self.directory.glob("episodes_*.parquet"))

    def open(self, config: dict[str, Any], resume: bool) -> set[int]:
        """Start or resume: the episode ids already done (empty for a new run)."""
        saved = self.directory / "config.json"
        defining = results_defining(config)
        if not resume:
            if self.files():
                raise UserError(f"hydra.run.dir={str(self.directory.parent)!r} is not allowed: it holds the partial "
                                "results of an interrupted sweep; add resume=true to finish it, or choose another "
                                "hydra.run.dir")
            self.directory.mkdir(parents=True, exist_ok=True)
            atomic_write_text(saved, json.dumps(defining, indent=2, sort_keys=True, default=str))
            return set()
        if not saved.is_file():
            raise UserError(f"resume=true is not allowed: {self.directory.parent} holds no interrupted sweep "
                            "(no chunks/config.json)")
        previous = json.loads(saved.read_text())
        current = json.loads(json.dumps(defining, sort_keys=True, default=str))
        if previous != current:
            differing = [key for key, _, _ in differences(previous, current)]
            raise UserError(f"resume=true is not allowed: the config differs from the interrupted run's in "
                            f"{', '.join(differing)}; resume with the same settings")
        done: set[int] = set()
        for path in self.files():
            done.update(pd.read_parquet(path, columns=["episode"])["episode"].tolist())
        return done

    def write(self, rows: list[dict[str, Any]]) -> None:
        """One finished chunk's rows, atomically (its failed episodes are not stored: a resume runs them again)."""
        if rows:
            episodes = sorted(row["episode"] for row in rows)
            atomic_write_parquet(self.directory / f"episodes_{episodes[0]:07d}_{episodes[-1]:07d}.parquet",
                                 pd.DataFrame(rows))

    def read_all(self) -> pd.DataFrame:
        """Every chunk's rows, sorted by episode."""
        frames = [pd.read_parquet(path) for path in self.files()]
        if not frames:
            return pd.DataFrame(columns=["episode"])
        return pd.concat(frames, ignore_index=True).sort_values("episode", kind="stable").reset_index(drop=True)

    def remove(self) -> None:
        """Drop the chunks once the run's episodes.parquet is written."""
        for path in self.files():
            path.unlink()
        (self.directory / "config.json").unlink(missing_ok=True)
        self.directory.rmdir()
