"""hoverkit.cli — the command line, reports and plots."""
