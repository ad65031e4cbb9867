"""The paper's numbers as files, paper_tables/reference/<id>.json (format in that folder's README),
read as JSON: a spec checks the rows it names (benchmark.specs.schema), and the report sets them
beside ours (benchmark.report.reference turns one into a summary table)."""

from __future__ import annotations

import json
from pathlib import Path


def load_reference(name: str, directory: Path) -> dict:
    """The parsed reference file `directory/<name>.json`; a file without columns or rows is an error."""
    path = Path(directory) / f"{name}.json"
    data = json.loads(path.read_text())
    for key in ("columns", "rows"):
        if key not in data:
            raise ValueError(f"{path}: a paper reference needs {key!r}")
    return data
