"""Generate docs/parameters.md from the comments in conf/ (one source of truth).

Every parameter line in a group YAML reads ``key: value  # [unit] ours: reason``
(or ``paper: ...``). This collects them into two tables, the paper's facts and
our choices, so the docs can never drift from the configs.

    python -m spap.tools.docs_table      # rewrites docs/parameters.md
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

from spap.config.paths import CONF_DIR

_LINE = re.compile(
    r"^(?P<key>[A-Za-z_]\w*):\s*(?P<value>[^#]*?)\s*#\s*\[(?P<unit>[^\]]*)\]\s*(?P<rest>.*)$"
)
_SOURCE = re.compile(r"^(?P<source>paper|ours)\b:?\s*(?P<reason>.*)$")
# One representative file per set of parameters (idm1/2/3 share theirs, spap/spap_agg, greedy/greedy_agg and
# mpc/mpc_agg theirs).
FILES = [
    "sweep.yaml",
    "scenario/default.yaml",
    "scenario/uncertain_speed.yaml",
    "planner/idm1.yaml",
    "planner/spap.yaml",
    "planner/greedy.yaml",
    "planner/mpc.yaml",
    "prediction/noisy.yaml",
    "prediction/overconfident.yaml",
    "aggressiveness/uniform.yaml",
    "stress/none.yaml",
    "backend/loky.yaml",
    "tracking/mlflow.yaml",
    "experiment/figure_p1.yaml",
    "experiment/table2.yaml",
    "experiment/mechanism.yaml",
    "experiment/uncertain_speed.yaml",
    "experiment/stress.yaml",
    "bench.yaml",
]
# files whose keys are top-level keys (a group's file holds its group's keys)
TOP_LEVEL = ("sweep.yaml", "bench.yaml", "replay.yaml", "experiment/")


def key_prefix(name: str) -> str:
    """The prefix of the keys of the config file ``name`` (relative to conf/): ``group.`` or none."""
    return "" if name.startswith(TOP_LEVEL) else name.split("/")[0] + "."


def parameter_rows(conf_dir: Path = CONF_DIR) -> list[dict[str, str]]:
    """Rows (key, value, unit, source, reason) of every commented parameter of FILES."""
    rows = []
    for name in FILES:
        prefix = key_prefix(name)
        for line in (conf_dir / name).read_text().splitlines():
            match = _LINE.match(line)
            if not match:
                continue
            source = _SOURCE.match(match["rest"])
            rows.append(
                {
                    "key": prefix + match["key"],
                    "value": match["value"].strip(),
                    "unit": match["unit"],
                    "source": source["source"] if source else "",
                    "reason": source["reason"] if source else match["rest"],
                    "file": f"conf/{name}",
                }
            )
    return rows


def _table(rows: list[dict[str, str]]) -> list[str]:
    lines = ["| key | value | unit | reason | file |", "|---|---|---|---|---|"]
    lines += [
        f"| `{r['key']}` | `{r['value']}` | {r['unit']} | {r['reason']} | {r['file']} |"
        for r in rows
    ]
    return lines


def render(conf_dir: Path = CONF_DIR) -> str:
    """The Markdown page."""
    rows = parameter_rows(conf_dir)
    out = [
        "# Parameters",
        "",
        "Generated from the comments in `conf/` by `python -m spap.tools.docs_table`;",
        "a test fails when this page and the configs disagree. Every value is a Hydra override,",
        "e.g. `scenario.min_gap_m=12` or `planner.n_samples=100`.",
        "",
        "## Fixed by the paper",
        "",
    ]
    out += _table([r for r in rows if r["source"] == "paper"])
    out += [
        "",
        "## Our choices (the paper does not state them)",
        "",
        "Calibrated so that the paper's *pattern* holds (docs/targets.md); none of these is the paper's.",
        "",
    ]
    out += _table([r for r in rows if r["source"] == "ours"])
    return "\n".join(out) + "\n"


def main() -> None:
    root = CONF_DIR.parent
    (root / "docs" / "parameters.md").write_text(render())
    print("wrote docs/parameters.md", file=sys.stderr)


if __name__ == "__main__":
    main()
