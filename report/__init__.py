"""The design-review report: one self-contained HTML page (and its PDF) built from the result
objects of an audit (docs/design.md §8).

:mod:`.model` gathers the report's content (the audit, the provenance, the closed-loop run),
:mod:`.provenance` says which input and which hoverkit, :mod:`.svg` draws the figures as inline
SVG, :mod:`.html` renders the page through its Jinja2 template and :mod:`.browser` drives a
headless Chromium (screenshot, rendered DOM, network and console log, PDF).
"""
