"""Data: recordings, expert datasets, the published-archive reader and the simulator of human pairs."""
