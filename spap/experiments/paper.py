"""The paper's published numbers (copied from its Tables I and II into spap/data as CSV)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

DATA_DIR = Path(__file__).resolve().parent.parent / "data"


def paper_table1() -> pd.DataFrame:
    """planner (display name), safety_rate, average_speed, final_speed."""
    return pd.read_csv(DATA_DIR / "paper_table1.csv")


def paper_table2() -> pd.DataFrame:
    """n_samples, time_cost_s, safety_rate, average_speed, final_speed."""
    return pd.read_csv(DATA_DIR / "paper_table2.csv")
