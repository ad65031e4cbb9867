"""The paper's numbers, paper_tables/reference/<id>.json (format in that folder's README; read by
benchmark.specs.paper_reference, where a spec checks them too), as a summary with the columns of
benchmark.report.stats (keys, label, <metric>_mean, <metric>_std), so that "paper vs ours" is a
match on the row keys."""

from __future__ import annotations

import math
from collections.abc import Sequence

import pandas as pd

from benchmark.report.stats import column


def reference_summary(reference: dict, keys: Sequence[str]) -> pd.DataFrame:
    """One row per paper row, in the paper's order: its values of `keys` (None where the row has no
    such key, e.g. mode in Table 2), its label, and the mean and std of each of the reference's
    columns; NaN where the paper prints no std or leaves the cell as "-"."""
    metrics = list(reference["columns"])
    rows = []
    for row in reference["rows"]:
        out = {k: row.get(k) for k in keys}
        out["label"] = row.get("label", "")
        for metric in metrics:
            cell = row["metrics"].get(metric) or {}
            for stat in ("mean", "std"):
                value = cell.get(stat)
                out[column(metric, stat)] = math.nan if value is None else float(value)
        rows.append(out)
    return pd.DataFrame(rows, columns=[*keys, "label", *(column(m, s) for m in metrics for s in ("mean", "std"))])
