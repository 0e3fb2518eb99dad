"""Where numba keeps hoverkit's compiled kernels.

numba's ``cache=True`` writes its cache beside the module, i.e. into site-packages for a regular
install; ``pip uninstall`` does not remove those files, and a later ``pip install -e .`` then
finds a stray ``hoverkit/alloc/__pycache__`` that shadows the editable package.  So, unless the
user chose a place (``NUMBA_CACHE_DIR``), hoverkit's kernels are cached in the user's cache
folder (``$XDG_CACHE_HOME/hoverkit/numba``, default ``~/.cache/hoverkit/numba``).  Import this
module before decorating a kernel.  (numba's setting is process-wide: other packages' cached
kernels compiled after this import land there too, each under its own source path.)
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numba


def _cache_dir() -> str | None:
    if os.environ.get("NUMBA_CACHE_DIR") or numba.config.CACHE_DIR:
        return None  # the user's choice stands
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    folder = base / "hoverkit" / "numba"
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError:  # not writable: numba's own fallbacks apply
        return None
    return str(folder)


_folder = _cache_dir()
if _folder:
    numba.config.CACHE_DIR = _folder
