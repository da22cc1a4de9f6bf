"""Runtime: files written atomically, configs, run folders and executors shared by every stage."""
