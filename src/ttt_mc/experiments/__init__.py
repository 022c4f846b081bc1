"""Grids of runs and what is made of them: the sweep runner's skip/resume, the tidy results table, the report."""
