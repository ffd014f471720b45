"""Campaigns of trials: planning (seeds, randomized values, faults), the worker, results folders."""
