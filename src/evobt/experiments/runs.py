"""One run of an experiment: what it is, and doing it (new, resumed or already done)."""

from __future__ import annotations

import json
import shutil
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from evobt.errors import EvobtError
from evobt.gp.config import make_config
from evobt.learn import learn, resume
from evobt.learn.lock import folder_lock
from evobt.learn.session import RunFolder


@dataclass(frozen=True)
class RunSpec:
    condition: str
    index: int
    config: dict[str, Any]
    folder: str


@dataclass(frozen=True)
class RunOutcome:
    condition: str
    index: int
    folder: str
    error: str = ""

    @property
    def ok(self) -> bool:
        return not self.error


def is_finished(folder: Path) -> bool:
    meta = RunFolder(folder).read_meta()
    return meta.get("status") == "finished" and (folder / "final.json").exists()


def execute_run(spec: RunSpec) -> RunOutcome:
    """Run, resume or keep one run; never raises (a failure is reported in the outcome)."""
    folder = Path(spec.folder)
    try:
        if not is_finished(folder):
            run_folder = RunFolder(folder)
            if (run_folder.checkpoints / "checkpoint.json").exists():
                resume(folder, quiet=True, execution={"workers": spec.config.get("workers", 1)})
            else:
                if folder.exists():
                    with folder_lock(folder):  # a folder that another process writes in is refused, not removed
                        shutil.rmtree(folder)
                learn(make_config(spec.config), folder, quiet=True)
        return RunOutcome(spec.condition, spec.index, spec.folder)
    except EvobtError as exc:
        return RunOutcome(spec.condition, spec.index, spec.folder, str(exc))
    except Exception as exc:  # a bug must not stop the other runs; keep where it happened
        where = traceback.extract_tb(exc.__traceback__)[-1]
        return RunOutcome(
            spec.condition, spec.index, spec.folder, f"{type(exc).__name__}: {exc} ({where.filename}:{where.lineno})"
        )


def read_json(path: Path) -> dict[str, Any]:
    return json.loads(path.read_text(encoding="utf-8"))
