"""hoverkit.feasibility — hover sets, LPs/QPs, audits."""
