"""Plots and videos of recorded runs (read from bags, so any run can be looked at later)."""
