"""The one progress bar of the command line (tqdm) on stderr: live in a terminal, a line every 30 s in a log."""

import sys

from tqdm import tqdm


def progress_bar(iterable=None, **options) -> tqdm:
    return tqdm(iterable, file=sys.stderr, dynamic_ncols=True, mininterval=0.1 if sys.stderr.isatty() else 30.0, **options)
