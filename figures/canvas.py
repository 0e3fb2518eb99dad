"""Where every figure is drawn and how it leaves: a matplotlib ``Figure`` on the Agg canvas (no
display, no pyplot state), written as PNG, SVG or PDF bytes, or as an inline ``<svg>`` element
whose ids carry a prefix (many figures in one HTML page)."""

from __future__ import annotations

import io
import re

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

#: The resolution of a raster figure [dots per inch].
DPI = 110


def new_figure(width: float, height: float, *, dpi: int = DPI) -> Figure:
    """A figure of ``width`` x ``height`` inches on its own Agg canvas (thread- and
    process-safe: pyplot's global figure list is not involved, so nothing needs closing)."""
    fig = Figure(figsize=(width, height), dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def figure_bytes(fig: Figure, file_format: str) -> bytes:
    """The figure as ``png``, ``svg`` or ``pdf`` bytes, cropped to what is drawn."""
    buf = io.BytesIO()
    fig.savefig(buf, format=file_format, bbox_inches="tight")
    return buf.getvalue()


def svg_element(fig: Figure, prefix: str) -> str:
    """``fig`` as an inline ``<svg>`` element: text as ``<text>``, no prologue, no metadata,
    every id (and every reference to one) prefixed with ``prefix``."""
    import matplotlib

    buf = io.StringIO()
    with matplotlib.rc_context({"svg.fonttype": "none", "svg.hashsalt": prefix}):
        fig.savefig(buf, format="svg", metadata={"Date": None})
    text = buf.getvalue()
    text = text[text.index("<svg") :]
    text = re.sub(r"<metadata>.*?</metadata>", "", text, flags=re.S)
    text = re.sub(r'\bid="([^"]+)"', rf'id="{prefix}-\1"', text)
    text = re.sub(r"url\(#([^)]+)\)", rf"url(#{prefix}-\1)", text)
    text = re.sub(r'xlink:href="#([^"]+)"', rf'xlink:href="#{prefix}-\1"', text)
    return text.strip()
