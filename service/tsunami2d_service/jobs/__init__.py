"""Jobs: the SQLite store (queue and truth), the executor interface and its local process
pool, the function a worker runs, and the scheduler that connects them."""
