#!/usr/bin/env python3
"""Rewrites the settings table of docs/blender.md from aomap's settings schema.

    python integrations/blender/settings_table.py           # rewrite the table
    python integrations/blender/settings_table.py --check   # exit 1 when it is out of date

The table sits between the lines ``<!-- settings:begin -->`` and ``<!-- settings:end -->``
and lists the settings the add-on's panel shows (``schema.MAIN_SETTINGS``), with the help
texts, defaults and values of ``aomap.specs()``: the same source the panel's properties are
made from. Needs the aomap package.
"""

from __future__ import annotations

import argparse
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
DOC = os.path.join(os.path.dirname(os.path.dirname(HERE)), "docs", "blender.md")
BEGIN, END = "<!-- settings:begin -->", "<!-- settings:end -->"

sys.path.insert(0, HERE)


def rewritten(text: str) -> str:
    """``text`` with the block between the markers replaced by the current table."""
    import aomap
    from aomap_bake import schema

    start, end = text.index(BEGIN) + len(BEGIN), text.index(END)
    return text[:start] + "\n" + schema.markdown_table(aomap.specs()) + text[end:]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only check, write nothing")
    args = parser.parse_args(argv)
    with open(DOC, encoding="utf-8") as f:
        text = f.read()
    new = rewritten(text)
    if args.check:
        if new != text:
            print(f"{DOC}: the settings table is out of date; run {sys.argv[0]}", file=sys.stderr)
            return 1
        return 0
    if new != text:
        with open(DOC, "w", encoding="utf-8") as f:
            f.write(new)
    return 0


if __name__ == "__main__":
    sys.exit(main())
