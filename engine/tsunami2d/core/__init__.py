"""The engine's foundation, used by every layer above and using none: errors, units and their
conversion factors, polygon geometry, where compiled kernels are cached, threading, progress."""
