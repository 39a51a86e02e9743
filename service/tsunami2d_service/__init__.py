"""Tsunami2D job service (OGC API - Processes). Placeholder until the service issue lands."""
