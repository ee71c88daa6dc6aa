"""The side process that logs one live run: ``python -m spap.tracking.agent`` (started by spap.tracking.session).

It is started with the command (``python -m spap.tracking.agent [URI]``), before the command knows
whether it will track, and imports MLflow and opens the store at URI (the likely one) at once: that
import (~2-3 s of CPU) overlaps the command's own single-threaded start on the otherwise idle core
instead of adding to the run.

Protocol, one JSON object per line on stdin: first the start ``{"uri", "experiment", "run_dir",
"pipeline", "config", "overrides", "parent_id", "continue_run", "limits"}``; it answers
``{"run_id": ...}`` on stdout once the run exists. Then ``{"status": "FINISHED" | "KILLED" | "FAILED" |
"REFUSED"}``: FINISHED logs the finished run directory (metrics, files, children); REFUSED deletes a
run whose command was refused. End of input without a status (the pipeline died) marks the run
KILLED. Problems go to stderr, one line each; exit code 1.
"""

from __future__ import annotations

import dataclasses
import json
import re
import signal
import sys
from pathlib import Path
from typing import Any

from spap.sweep.manifest import build_manifest, run_start
from spap.tracking.content import (
    ArtifactLimits,
    RunContent,
    params_of,
    provenance_tags,
    run_content,
    run_name,
)

STATUSES = ("FINISHED", "KILLED", "FAILED", "REFUSED")


def start_content(start: dict[str, Any]) -> RunContent:
    """What is known of a run when it starts: its config as params, provenance as tags."""
    run_dir = Path(start["run_dir"])
    began = run_start()
    began = dataclasses.replace(began, utc=start.get("started_utc") or began.utc)
    manifest = build_manifest(start["pipeline"], start["config"], start["overrides"], began)
    tags = {k: v for k, v in provenance_tags(manifest, run_dir).items() if k != "finished_utc"}
    return RunContent(
        run_dir,
        start["pipeline"],
        run_name(run_dir, manifest),
        params=params_of(start["config"]),
        tags=tags,
    )


def warm_up(uri: str | None) -> Any:
    """Import MLflow and open the store the command will most likely log to, before there is anything to log:
    the agent starts with the command, and these ~3 s of CPU overlap the command's own start (Hydra, SUMO, the
    preflight). Returns the store, or None (it is opened again, and fails loudly, once the run starts)."""
    from spap.tracking.store import Store, sqlite_path

    database = sqlite_path(uri) if uri else None
    if uri is None or database is None or not database.is_file():
        # a refused command must not leave a new store behind
        import mlflow.tracking  # noqa: F401  (the import alone is most of the cost)

        return None
    try:
        return Store(uri)
    except Exception:
        return None


def serve(lines: Any, answer: Any, uri_guess: str | None = None) -> None:
    """Handle the protocol on ``lines`` (an iterator of text lines), answering on ``answer``; no start line (the
    command was refused, or did not track) ends it quietly."""
    from spap.tracking.store import Store

    guessed = warm_up(uri_guess)
    first = next(lines, "")
    if not first.strip():
        return
    start = json.loads(first)
    store = guessed if guessed is not None and guessed.uri == start["uri"] else Store(start["uri"])
    content = start_content(start)
    run_id = store.begin(
        content, start["experiment"], start.get("parent_id"), start.get("continue_run", True)
    )
    answer.write(json.dumps({"run_id": run_id}) + "\n")
    answer.flush()
    status = "KILLED"
    for line in lines:
        if line.strip():
            status = json.loads(line)["status"]
            break
    if status == "FINISHED":
        store.complete(
            run_id,
            run_content(content.run_dir, ArtifactLimits(**start.get("limits", {}))),
            start["experiment"],
        )
    elif status == "REFUSED":
        store.delete(run_id)
    else:
        store.end(run_id, status)


def main() -> None:
    # Ctrl-C is the pipeline's to handle; it tells us the status
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        serve(iter(sys.stdin.readline, ""), sys.stdout, sys.argv[1] if len(sys.argv) > 1 else None)
    # any failure of the store: the pipeline warns, its results are already written
    except Exception as exc:
        message = (
            re.sub(r"\s*(\[SQL:|\(Background on this error).*", "", " ".join(str(exc).split()))
            or type(exc).__name__
        )
        print(f"{type(exc).__name__}: {message[:500]}", file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
