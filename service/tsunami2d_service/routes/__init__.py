"""HTTP routes; each handler is a few lines around the modules that do the work."""
