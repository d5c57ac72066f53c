"""Which code produced an artifact (a trained policy, the results page)."""

from __future__ import annotations

import subprocess
from pathlib import Path

DIRTY_SUFFIX = "-dirty"
"""Appended to the commit when tracked files differ from it."""


CODE_DIR = Path(__file__).resolve().parent
"""This package's directory: the default repository to ask."""


def git_commit(where: str | Path = CODE_DIR) -> str:
    """Short commit of the repository holding ``where`` (default: this code), with
    :data:`DIRTY_SUFFIX` if tracked files differ from it; ``unknown`` outside a repository."""

    def git(*args: str) -> str:
        out = subprocess.run(
            ["git", *args], capture_output=True, text=True, timeout=5, check=False, cwd=where
        )
        return out.stdout.strip()

    try:
        commit = git("rev-parse", "--short", "HEAD")
        if not commit:
            return "unknown"
        dirty = git("status", "--porcelain", "--untracked-files=no")
        return commit + (DIRTY_SUFFIX if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"
