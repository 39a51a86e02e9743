"""What is made of loads and results: the breakwater design check, the reference cases the
engine is validated against, and figures."""
