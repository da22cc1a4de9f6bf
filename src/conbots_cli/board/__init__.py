"""The board: the teacher–learner dynamics (the one place they live) and its gymnasium environments."""
