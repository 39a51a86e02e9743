"""Python client for the Tsunami2D job service. Placeholder until the client issue lands."""
