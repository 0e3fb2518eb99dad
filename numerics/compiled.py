"""Where numba keeps hoverkit's compiled kernels.

numba's ``cache=True`` writes its cache beside the module, i.e. into site-packages for a regular
install; ``pip uninstall`` does not remove those files, and a later ``pip install -e .`` then
finds a stray ``hoverkit/alloc/__pycache__`` that shadows the editable package.  So, unless the
user chose a place (``NUMBA_CACHE_DIR``), hoverkit's kernels are cached in the user's cache
folder (``$XDG_CACHE_HOME/hoverkit/numba``, default ``~/.cache/hoverkit/numba``); when that
folder cannot be written (a read-only home, a sandbox), in a private folder of the system's
temporary directory (``hoverkit-numba-<uid>``, mode 0700), and when neither can be written,
with caching off (every kernel is compiled in memory) -- never beside the package.  Import this
module before decorating a kernel.  (numba's setting is process-wide: other packages' cached
kernels compiled after this import land there too, each under its own source path.)
"""

from __future__ import annotations

import os
import tempfile
import threading
from pathlib import Path

import numba


def _writable(folder: Path) -> bool:
    """Whether ``folder`` exists (it is created) and a file can be written in it."""
    try:
        folder.mkdir(parents=True, exist_ok=True, mode=0o700)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError:
        return False
    return True


def _cache_dir() -> str | None:
    """The folder for numba's cache, ``""`` to turn caching off, ``None`` for the user's own
    ``NUMBA_CACHE_DIR``."""
    if os.environ.get("NUMBA_CACHE_DIR") or numba.config.CACHE_DIR:
        return None  # the user's choice stands
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    uid = os.getuid() if hasattr(os, "getuid") else os.getpid()
    for folder in (
        base / "hoverkit" / "numba",
        Path(tempfile.gettempdir()) / f"hoverkit-numba-{uid}",
    ):
        if _writable(folder):
            return str(folder)
    return ""


def _disable_caching() -> None:
    """Compile every kernel in memory: numba's ``cache=True`` then neither reads nor writes."""
    from numba.core.caching import NullCache
    from numba.core.dispatcher import Dispatcher

    def enable_caching(self) -> None:
        self._cache = NullCache()

    Dispatcher.enable_caching = enable_caching


_folder = _cache_dir()
if _folder:
    numba.config.CACHE_DIR = _folder
elif _folder == "":
    _disable_caching()


_COMPILING = threading.Lock()
#: ``id()`` of the dispatchers :func:`compiled_once` has made (they live as long as their modules)
_READY: set[int] = set()


def compiled_once(kernel, signature):
    """``kernel`` (a numba dispatcher) compiled, or loaded from the cache, for ``signature``
    alone, its compilation then disabled (so a writable array converts to the read-only
    signature instead of compiling another); done once, under a lock, so that threads asking
    at once all get the one compiled kernel (numba refuses ``compile`` once disabled).  A kernel
    made once is recognised by identity (numba's ``signatures`` costs 20 µs a call)."""
    if id(kernel) in _READY:
        return kernel
    with _COMPILING:
        if not kernel.signatures:
            kernel.compile(signature)
            kernel.disable_compile()
        _READY.add(id(kernel))
    return kernel
