"""A figure's caption read off what it draws: its panels, and each vertical line and shading
of its legend named by how it is drawn (colour and line style in words), so that the report's
text says what the eye sees (the recovery figure's caption)."""

from __future__ import annotations

import numpy as np

#: Colour names of the captions (matplotlib's tab colours, black, grey).
COLOUR_NAMES = {
    "#000000": "black",
    "#1f77b4": "blue",
    "#ff7f0e": "orange",
    "#2ca02c": "green",
    "#d62728": "red",
    "#9467bd": "purple",
    "#8c564b": "brown",
    "#e377c2": "pink",
    "#7f7f7f": "grey",
    "#808080": "grey",
    "#bcbd22": "olive",
    "#17becf": "cyan",
    "#fde0dd": "pale red",
    "#fff7bc": "pale yellow",
    "#e5f5e0": "pale green",
}
#: Line styles in words (matplotlib's names, as ``Line2D.get_linestyle`` gives them).
STYLE_NAMES = {"-": "solid", "--": "dashed", ":": "dotted", "-.": "dash-dotted"}


def colour_name(colour) -> str:
    """``"black"``, ``"green"`` ... for a matplotlib colour (its hex code when unnamed)."""
    from matplotlib.colors import to_hex

    code = to_hex(colour)
    return COLOUR_NAMES.get(code, code)


def vertical_lines(fig) -> list[tuple[str, str, float]]:
    """Every vertical line drawn across a panel of ``fig`` (an ``axvline``: two points at one
    x spanning the panel) as ``(style, colour, x)``, each once."""
    out: list[tuple[str, str, float]] = []
    for ax in fig.axes:
        for line in ax.get_lines():
            x = np.asarray(line.get_xdata(), dtype=float)
            y = np.asarray(line.get_ydata(), dtype=float)
            if len(x) == 2 and x[0] == x[1] and tuple(y) == (0.0, 1.0):
                style = STYLE_NAMES.get(line.get_linestyle(), "broken")
                item = (style, colour_name(line.get_color()), float(x[0]))
                if item not in out:
                    out.append(item)
    return out


def figure_caption(fig) -> str:
    """A caption read off a matplotlib figure: its panels top to bottom (their y labels and
    legend titles), then what the figure's own legend says each vertical line and shading is,
    each named by how it is drawn (``the solid black line: rotor 1 fails, 2 s``)."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    panels = []
    for ax in sorted(fig.axes, key=lambda a: -a.get_position().y1):
        label = ax.get_ylabel()
        if not label:
            continue
        legend = ax.get_legend()
        title = legend.get_title().get_text() if legend is not None else ""
        panels.append(f"{label} ({title})" if title else label)
    text = "Panels, top to bottom: " + "; ".join(panels) + "."
    keys = []
    for legend in fig.legends:
        for handle, label in zip(legend.legend_handles, legend.get_texts(), strict=False):
            words = label.get_text()
            if isinstance(handle, Patch):
                keys.append(f"shaded {colour_name(handle.get_facecolor())}: {words}")
            elif isinstance(handle, Line2D):
                style = STYLE_NAMES.get(handle.get_linestyle(), "broken")
                keys.append(f"the {style} {colour_name(handle.get_color())} line: {words}")
    if keys:
        text += " Across every panel, " + "; ".join(keys) + "."
    return text
