"""``hrt tree``: print the needs behaviour tree every robot runs (py_trees' drawing of it).

py_trees draws a tree in unicode or in ASCII, and the two differ only in the marks of a tree's statuses and of
composites with memory; this tree is drawn without statuses and its composites have no memory, so the drawing
is plain ASCII either way. ``--ascii`` is kept, so that scripts which pass it keep working, and does nothing else.
"""

from __future__ import annotations

import argparse

HELP = "print the needs behaviour tree (Fig. 2) that every robot runs"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--ascii", action="store_true",
                        help="no effect: the drawing is plain ASCII already (kept for scripts that pass it)")


def run(args: argparse.Namespace) -> int:
    from hrt.tree import render_tree

    print(render_tree())
    return 0
