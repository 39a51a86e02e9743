"""What runs and why: each physics term on or off with its reason (terms.py), and the plan as
the compiled step sees it, one numba type per combination of terms (key.py)."""
