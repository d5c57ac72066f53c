"""Recover a recording whose recorder was killed (SIGKILL, power loss): a valid MCAP again.

    ros2 run et_server recover runs/demo/run.mcap            # writes runs/demo/run.recovered.mcap
    python -m et_server.recover run.mcap -o fixed.mcap

The recorder closes a chunk every ``flush_period_s`` (0.5 s), so a killed recording holds every
message up to its last flush; this rewrites them with a summary that rosbags, mcap's readers and
``ros2 bag`` accept. Exit 0 on success, 2 on a file that is not an MCAP recording.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from et_server.recording import recover


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("recording", type=Path, help="the killed recording (.mcap)")
    parser.add_argument("-o", "--output", type=Path, help="default: <name>.recovered.mcap")
    args = parser.parse_args(argv)
    source: Path = args.recording
    target = args.output or source.with_suffix(".recovered.mcap")
    if not source.is_file():
        print(f"recover: {source}: no such file", file=sys.stderr)
        return 2
    try:
        result = recover(source, target)
    except ValueError as error:
        print(f"recover: {error}", file=sys.stderr)
        return 2
    if result.channels == 0 and result.messages == 0 and result.problem:
        target.unlink(missing_ok=True)
        print(f"recover: {source}: not an MCAP recording ({result.problem})", file=sys.stderr)
        return 2
    state = "was complete" if result.complete else f"stopped at: {result.problem or 'end'}"
    print(
        f"recover: {result.messages} messages on {result.channels} topics -> {target} "
        f"(source {state})"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
