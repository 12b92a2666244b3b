"""Floating-base rigid-body dynamics (eqs 1-3) and time-varying DCM relations (eqs 4-9)."""
