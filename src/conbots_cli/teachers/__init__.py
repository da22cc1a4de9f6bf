"""Teachers: policies and their files, teacher training (GAIL) and teacher quality."""
