"""A scene in SI made into the arrays a run steps: discs and elements, material-pair tables and
the critical step (model.py), fills settled by the engine's own dynamics (fill.py), prescribed
kinematics (kinematics.py), the phases' damping and the domain (phases.py), the time step
(timestep.py)."""
