"""hoverkit's figures, drawn once for every consumer: ``hoverkit plot`` writes them to files,
the design-review report inlines them as SVG (docs/design.md §1)."""

__all__: list[str] = []
