"""Results written chunk by chunk as episodes finish, so an interrupted sweep can resume.

Each finished chunk goes to ``DIR/chunks/episodes_<first>_<last>.parquet`` atomically
(temp name, then rename): a killed run leaves only complete chunks. ``DIR/chunks/config.json``
holds what defines the episodes' results; resuming with anything else there is refused. Each
chunk also carries a fingerprint of that config in its parquet metadata; on resume, a chunk that
cannot be read, carries another fingerprint, or holds episodes it should not (outside the run,
not those its name says, or already in another chunk) is reported, moved to ``DIR/set_aside/``
and its episodes run again, so nothing that does not belong to the run is ever merged.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from spap.config.diff import differences
from spap.config.schema import stress_changes
from spap.errors import UserError
from spap.sweep.outputs import atomic_write_parquet, atomic_write_text

# Keys that do not change any episode's result: they may differ on resume.
RESUME_FREE_KEYS = (
    "n_jobs",
    "progress",
    "record",
    "record_cap",
    "resume",
    "tracking",
    "on_failure",
)
BACKEND_RESUME_FREE_KEYS = (
    "chunk_episodes",
    "connect_timeout_s",
    "no_worker_timeout_s",
    "tls_ca_file",
    "tls_cert_file",
    "tls_key_file",
)
# scenario keys that act only with several surrounding vehicles (scenario.vehicles > 1)
TRAFFIC_KEYS = ("vehicles", "traffic_gap0_m", "traffic_clearance_m", "traffic_draws_max")
FINGERPRINT_KEY = b"spap.results_defining_sha256"  # parquet metadata of each chunk
SET_ASIDE_DIR = "set_aside"  # chunks that a resume found damaged or foreign, kept for inspection
# [episodes] ours: rows per row group of episodes.parquet (bounds the merge's memory)
ROW_GROUP_EPISODES = 10_000

log = logging.getLogger(__name__)


def results_defining(config: dict[str, Any]) -> dict[str, Any]:
    """The part of a resolved config that determines the episodes' results."""
    out = {k: v for k, v in config.items() if k not in RESUME_FREE_KEYS}
    out["backend"] = {
        k: v for k, v in out.get("backend", {}).items() if k not in BACKEND_RESUME_FREE_KEYS
    }
    # an unperturbed stress group: the same results as a run saved before stress existed
    if not stress_changes(out.get("stress") or {}):
        out.pop("stress", None)
    # one surrounding vehicle: the traffic keys act on nothing (as in a run saved before traffic existed)
    scenario = out.get("scenario")
    if isinstance(scenario, dict) and scenario.get("vehicles", 1) == 1:
        out["scenario"] = {k: v for k, v in scenario.items() if k not in TRAFFIC_KEYS}
    return out


def chunk_name(first: int, last: int) -> str:
    """File name of the chunk holding episodes ``first`` .. ``last`` (zero-padded: names sort as episodes do)."""
    return f"episodes_{first:07d}_{last:07d}.parquet"


def episode_range(path: Path) -> tuple[int, int]:
    """(first, last) episode that a chunk's file name says it holds."""
    first, last = path.stem.split("_")[1:3]
    return int(first), int(last)


class ChunkStore:
    """The chunk files of one run directory."""

    def __init__(self, run_dir: Path) -> None:
        self.directory = Path(run_dir) / "chunks"
        self.fingerprint = b""  # of the run's results-defining config, set by ``open``
        self._schema: pa.Schema | None = None  # the first written chunk's (``_table``)

    def files(self) -> list[Path]:
        return sorted(self.directory.glob("episodes_*.parquet"))

    def open(self, config: dict[str, Any], resume: bool) -> set[int]:
        """Start or resume: the episode ids already done (empty for a new run)."""
        saved = self.directory / "config.json"
        defining = results_defining(config)
        canonical = json.dumps(defining, sort_keys=True, default=str)
        self.fingerprint = hashlib.sha256(canonical.encode()).hexdigest().encode()
        self._schema = None
        if not resume:
            if self.files():
                raise UserError(
                    f"hydra.run.dir={str(self.directory.parent)!r} is not allowed: it holds the partial "
                    "results of an interrupted sweep; add resume=true to finish it, or choose another "
                    "hydra.run.dir"
                )
            self.directory.mkdir(parents=True, exist_ok=True)
            atomic_write_text(saved, json.dumps(defining, indent=2, sort_keys=True, default=str))
            return set()
        if not saved.is_file():
            raise UserError(
                f"resume=true is not allowed: {self.directory.parent} holds no interrupted sweep "
                "(no chunks/config.json)"
            )
        previous = json.loads(saved.read_text())
        current = json.loads(canonical)
        if previous != current:
            differing = [key for key, _, _ in differences(previous, current)]
            raise UserError(
                f"resume=true is not allowed: the config differs from the interrupted run's in "
                f"{', '.join(differing)}; resume with the same settings"
            )
        done: set[int] = set()
        for path in self.files():
            episodes, problem = self._check(path, int(config["episodes"]), done)
            if problem:
                self._set_aside(path, problem)
            else:
                done.update(episodes)
        return done

    def _check(self, path: Path, n_episodes: int, done: set[int]) -> tuple[list[int], str]:
        """(the chunk's episode ids, "") if it belongs to this run, else ([], what is wrong with it)."""
        try:
            table = pq.read_table(path)
        except (OSError, pa.ArrowException) as exc:
            return [], f"it cannot be read ({str(exc).splitlines()[0]})"
        fingerprint = (table.schema.metadata or {}).get(FINGERPRINT_KEY)
        if fingerprint != self.fingerprint:
            return (
                [],
                "it was written by a run with another config"
                if fingerprint
                else "it carries no run fingerprint",
            )
        if "episode" not in table.column_names:
            return [], "it has no episode column"
        episodes = table.column("episode").to_pylist()
        first, last = episode_range(path)
        if (
            not episodes
            or min(episodes) != first
            or max(episodes) != last
            or len(set(episodes)) != len(episodes)
        ):
            return [], f"its episodes are not those its name says ({first}..{last}, each once)"
        if last >= n_episodes:
            return [], f"it holds episodes beyond this run's {n_episodes}"
        if done & set(episodes):
            return [], f"episodes {sorted(done & set(episodes))[:5]} are in another chunk too"
        return episodes, ""

    def _set_aside(self, path: Path, problem: str) -> None:
        target = self.directory.parent / SET_ASIDE_DIR
        target.mkdir(exist_ok=True)
        os.replace(path, target / path.name)
        log.warning(
            "set aside chunk %s: %s; its episodes run again (the file is in %s)",
            path.name,
            problem,
            target,
        )

    def write(self, rows: list[dict[str, Any]]) -> None:
        """One finished chunk's rows, atomically, with the run's fingerprint (its failed episodes are not stored:
        a resume runs them again)."""
        if rows:
            episodes = sorted(row["episode"] for row in rows)
            table = self._table(rows)
            path = self.directory / chunk_name(episodes[0], episodes[-1])
            tmp = path.with_name(f".{path.name}.tmp")
            pq.write_table(table, tmp)
            os.replace(tmp, path)

    def _table(self, rows: list[dict[str, Any]]) -> pa.Table:
        """The rows as pandas would store them (its types, NaN as null, its metadata) and the run's fingerprint.
        The first chunk goes through pandas; later ones with the same columns are built column by column in its
        schema (half the cost, in the driver, which shares the cores with the workers), through pandas again
        if they do not fit it."""
        schema = self._schema
        if schema is not None and list(rows[0]) == schema.names:
            try:
                table = pa.Table.from_arrays(
                    [
                        pa.array([row[name] for row in rows], type=field.type, from_pandas=True)
                        for name, field in zip(schema.names, schema)
                    ],
                    schema=schema,
                )
            except (pa.ArrowException, TypeError, ValueError):
                table = None  # e.g. a column that held only None so far: pandas types it again
            # a missing integer is a float column's NaN in pandas: pandas decides then
            if table is not None and not any(
                column.null_count for column in table.columns if pa.types.is_integer(column.type)
            ):
                return table
        table = pa.Table.from_pandas(pd.DataFrame(rows), preserve_index=False)
        table = table.replace_schema_metadata(
            {**(table.schema.metadata or {}), FINGERPRINT_KEY: self.fingerprint}
        )
        self._schema = table.schema
        return table

    def read(
        self, columns: list[str] | None = None, episodes: list[int] | None = None
    ) -> pd.DataFrame:
        """The chunks' rows (only ``columns``, only ``episodes`` if given), sorted by episode."""
        wanted = None if episodes is None else pa.array(sorted(set(episodes)), type=pa.int64())
        combined, batch, rows = [], [], 0
        for path in self.files():
            table = pq.read_table(path, columns=columns)
            batch.append(
                table if wanted is None else table.filter(pc.is_in(table.column("episode"), wanted))
            )
            rows += batch[-1].num_rows
            # one table per batch: a small table costs ~16 kB of schema and buffers
            if rows >= ROW_GROUP_EPISODES:
                combined.append(pa.concat_tables(batch).combine_chunks())
                batch, rows = [], 0
        if batch:
            combined.append(pa.concat_tables(batch).combine_chunks())
        if not combined:
            return pd.DataFrame(columns=["episode"])
        # no second copy
        frame = pa.concat_tables(combined).to_pandas(split_blocks=True, self_destruct=True)
        return frame.sort_values("episode", kind="stable").reset_index(drop=True)

    def write_merged(self, path: Path) -> None:
        """Every chunk into one parquet file at ``path``, in episode order, atomically, holding at most
        ``ROW_GROUP_EPISODES`` rows in memory (one row group). The chunks hold consecutive, non-overlapping
        ranges unless a resume with another chunk size filled gaps across chunk boundaries; then the rows
        are sorted in memory instead."""
        files = self.files()
        ranges = [episode_range(f) for f in files]
        if not files or any(prev[1] >= nxt[0] for prev, nxt in zip(ranges, ranges[1:])):
            atomic_write_parquet(path, self.read())
            return
        tmp = path.with_name(f".{path.name}.tmp")
        writer, batch, rows = None, [], 0
        try:
            for index, file in enumerate(files):
                table = pq.read_table(file)
                batch.append(
                    table.replace_schema_metadata(
                        {
                            k: v
                            for k, v in (table.schema.metadata or {}).items()
                            if k != FINGERPRINT_KEY
                        }
                    )
                )
                rows += table.num_rows
                # one row group per batch of chunks
                if rows >= ROW_GROUP_EPISODES or index == len(files) - 1:
                    writer = writer or pq.ParquetWriter(tmp, batch[0].schema)
                    writer.write_table(
                        pa.concat_tables([t.cast(writer.schema) for t in batch]),
                        row_group_size=max(rows, 1),
                    )
                    batch, rows = [], 0
        finally:
            if writer is not None:
                writer.close()
        os.replace(tmp, path)

    def remove(self) -> None:
        """Drop the chunks once the run's episodes.parquet is written."""
        for path in self.files():
            path.unlink()
        (self.directory / "config.json").unlink(missing_ok=True)
        self.directory.rmdir()
