"""The ``weldmap`` command line; pipeline stages register here as they land."""

from __future__ import annotations

import sys


def main(argv: list[str] | None = None) -> int:
    print("weldmap: no pipeline stage is available yet; see the project's open issues", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
