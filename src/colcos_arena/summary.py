"""``colcos-summary RUN_DIR|result.json``: print a run's outcome."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from colcos_arena import result
from colcos_arena.errors import ResultError


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="colcos-summary", description=__doc__)
    parser.add_argument("run", type=Path, help="run directory or its result.json")
    args = parser.parse_args(argv)
    path = args.run / "result.json" if args.run.is_dir() else args.run
    try:
        record = result.load(path)
    except (OSError, json.JSONDecodeError) as err:
        print(f"colcos-summary: cannot read {str(path)!r}: {err}", file=sys.stderr)
        return 1
    except ResultError as err:
        print(f"colcos-summary: {err}", file=sys.stderr)
        return 1
    print("\n".join(result.summary_lines(record, str(path.parent))))
    return 0


if __name__ == "__main__":
    sys.exit(main())
