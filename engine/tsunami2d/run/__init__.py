"""An analysis: turn-on, then the dynamic analysis with its disturbance events, recorders and
progress (simulate.py, events.py, recorders.py), and its cost before it runs (cost.py)."""
