"""Tests of amrdock.eval (the benchmark machinery; real experiments, small runs)."""
