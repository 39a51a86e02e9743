"""The disc model (the paper's): the disc system's arrays (system.py), contact laws
(contacts.py), the fused step and its compiled loop (integrate.py), the recorded walls' loads
(wall_loads.py), the Python stepper over them (stepper.py), the gravity turn-on (settle.py) and
the watchdog (watchdog.py)."""
