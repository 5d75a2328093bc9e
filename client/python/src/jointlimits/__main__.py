"""Command line of the Python package: `python -m jointlimits plot ...`
(jointlimits.plot)."""

import sys
from typing import Optional, Sequence

USAGE = """usage: python -m jointlimits COMMAND ...

commands:
  plot   draw a limit set's swing polygons and twist ranges (matplotlib):
         python -m jointlimits plot set.json (--joint NAME | --all)
             [--poses poses.csv] --out fig.png|fig.svg
"""


def main(argv: Optional[Sequence[str]] = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] in ("-h", "--help"):
        sys.stdout.write(USAGE)
        return 0 if args else 2
    if args[0] == "plot":
        from jointlimits.plot import main as plot_main
        return plot_main(args[1:])
    sys.stderr.write(f"python -m jointlimits: unknown command {args[0]!r}\n"
                     + USAGE)
    return 2


if __name__ == "__main__":
    sys.exit(main())
